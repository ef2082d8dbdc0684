//! The `handopt` binary: see `handopt --help`.
#![forbid(unsafe_code)]

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let code = handopt_cli::main_with_args(&args);
    std::process::exit(code);
}
