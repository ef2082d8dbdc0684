//! Design spaces and their variables (checked by `DesignSpace` itself).

use super::*;

/// Design spaces and their variables (checked by `DesignSpace` itself).
pub(super) fn module() -> Module {
    let mut t = Topic::default();
    // Design spaces.
    t.named_type::<SpaceRef>("DesignSpace");
    t.func("design_space", SpaceRef::default);
    t.func(
        "integer",
        |s: &mut SpaceRef, name: &str, lo: i64, hi: i64, step: i64| -> Rhai<()> {
            push(s, Variable::integer(name, lo, hi, step))
        },
    );
    t.func(
        "float",
        |s: &mut SpaceRef, name: &str, lo: f64, hi: f64| -> Rhai<()> {
            push(s, Variable::float(name, lo, hi, None))
        },
    );
    t.func(
        "float",
        |s: &mut SpaceRef, name: &str, lo: f64, hi: f64, step: f64| -> Rhai<()> {
            push(s, Variable::float(name, lo, hi, Some(step)))
        },
    );
    t.func(
        "choice",
        |s: &mut SpaceRef, name: &str, values: Array| -> Rhai<()> {
            let v = numbers(&values, "choice")?;
            push(s, Variable::choice(name, v))
        },
    );
    t.getter("size", |s: &mut SpaceRef| s.0.variables().len() as i64);
    t.into_module()
}
