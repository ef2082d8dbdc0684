//! Design spaces and their variables (checked by `DesignSpace` itself).

use super::*;

/// Design spaces and their variables (checked by `DesignSpace` itself).
pub(super) fn register_spaces(e: &mut Engine) {
    // Design spaces.
    e.register_type_with_name::<SpaceRef>("DesignSpace");
    e.register_fn("design_space", SpaceRef::default);
    e.register_fn(
        "integer",
        |s: &mut SpaceRef, name: &str, lo: i64, hi: i64, step: i64| -> Rhai<()> {
            push(
                s,
                Variable::Integer {
                    name: name.into(),
                    lo,
                    hi,
                    step,
                },
            )
        },
    );
    e.register_fn(
        "float",
        |s: &mut SpaceRef, name: &str, lo: f64, hi: f64| -> Rhai<()> {
            push(
                s,
                Variable::Float {
                    name: name.into(),
                    lo,
                    hi,
                    step: None,
                },
            )
        },
    );
    e.register_fn(
        "float",
        |s: &mut SpaceRef, name: &str, lo: f64, hi: f64, step: f64| -> Rhai<()> {
            push(
                s,
                Variable::Float {
                    name: name.into(),
                    lo,
                    hi,
                    step: Some(step),
                },
            )
        },
    );
    e.register_fn(
        "choice",
        |s: &mut SpaceRef, name: &str, values: Array| -> Rhai<()> {
            let v = numbers(&values, "choice")?;
            push(
                s,
                Variable::Choice {
                    name: name.into(),
                    values: v,
                },
            )
        },
    );
    e.register_get("size", |s: &mut SpaceRef| s.0.variables().len() as i64);
}
