//! A dynamic library that is not a handopt plugin: no entry symbol.

/// Something a library might export.
pub fn answer() -> i32 {
    42
}
