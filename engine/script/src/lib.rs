//! # handopt-script
//!
//! The Rhai embedding for study scripts: an engine with every limit set
//! explicitly and no module resolver (scripts read files only through
//! `load_hand`, confined to the script's directory and the project), errors
//! rendered as `path:LINE:COL: message` with the source line and a caret, and
//! the Rhai bridge ([`bridge`]: the modules a study sees, the compiled
//! [`Script`] and what it declares).

#![forbid(unsafe_code)]

pub mod bridge;

pub use bridge::{
    Comparison, Evaluated, HandRef, OptimiserSpec, ScoreError, Script, SpaceRef, Stage, Study,
    signatures,
};

use rhai::{AST, Engine};

/// Limits applied to every script engine.
pub mod limits {
    /// Maximum operations per script call (stops infinite loops).
    pub const MAX_OPERATIONS: u64 = 50_000_000;
    /// Maximum function-call depth.
    pub const MAX_CALL_LEVELS: usize = 64;
    /// Maximum expression nesting depth (global, in functions).
    pub const MAX_EXPR_DEPTH: (usize, usize) = (128, 64);
    /// Maximum string length (bytes): a 3-D view's page (`view(…).html`,
    /// at most 5 MB for the bundled hand's five grasps) is one.
    pub const MAX_STRING: usize = 8 << 20;
    /// Maximum array length. Rhai re-checks the size of the data on every
    /// change, so filling an array to its limit costs the square of it:
    /// 2^20 took 450 s for `loop { a.push(1) }`, 2^16 stops it in seconds.
    /// Studies hold lists of grasps, radii and values: far shorter.
    pub const MAX_ARRAY: usize = 1 << 16;
    /// Maximum map size.
    pub const MAX_MAP: usize = 1 << 16;
}

/// A Rhai engine with handopt's limits and no module resolver (scripts cannot
/// read files on their own).
pub fn engine() -> Engine {
    let mut e = Engine::new();
    e.set_max_operations(limits::MAX_OPERATIONS);
    e.set_max_call_levels(limits::MAX_CALL_LEVELS);
    e.set_max_expr_depths(limits::MAX_EXPR_DEPTH.0, limits::MAX_EXPR_DEPTH.1);
    e.set_max_string_size(limits::MAX_STRING);
    e.set_max_array_size(limits::MAX_ARRAY);
    e.set_max_map_size(limits::MAX_MAP);
    e.set_module_resolver(rhai::module_resolvers::DummyModuleResolver::new());
    e
}

/// Render an error at a position as `path:LINE:COL: message`, the source line
/// and a caret under the column.
pub fn render(path: &str, source: &str, message: &str, pos: rhai::Position) -> String {
    match (pos.line(), pos.position()) {
        (Some(line), col) => {
            let col = col.unwrap_or(1);
            let text = source.lines().nth(line - 1).unwrap_or("");
            format!(
                "{path}:{line}:{col}: {message}\n  {text}\n  {}^",
                " ".repeat(col.saturating_sub(1))
            )
        }
        _ => format!("{path}: {message}"),
    }
}

/// Compile a script, rendering a syntax error with its position.
pub fn compile(engine: &Engine, path: &str, source: &str) -> Result<AST, String> {
    engine
        .compile(source)
        .map_err(|e| render(path, source, &e.err_type().to_string(), e.position()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn syntax_error_has_position_and_caret() {
        let e = engine();
        let err = compile(&e, "scripts/x.rhai", "let a = 1;\nlet b = (2 + ;\n").unwrap_err();
        assert!(err.starts_with("scripts/x.rhai:2:"), "{err}");
        assert!(err.contains("let b = (2 + ;") && err.contains('^'), "{err}");
    }

    #[test]
    fn infinite_loop_is_stopped() {
        let e = engine();
        let r = e.eval::<i64>("let x = 0; loop { x += 1; }");
        assert!(r.is_err());
    }
}
