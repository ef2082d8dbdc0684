//! One topic of the script language as a `rhai::Module`.
//!
//! Each file of `study/` builds its module; `register` adds them to the
//! engine as global modules, so scripts call every function unqualified
//! (`mean(xs)`, not `statistics::mean(xs)`), exactly as when they were
//! registered on the engine one by one.

use rhai::{FuncRegistration, Module, RhaiNativeFunc};
use std::any::Any;

/// A module being built: functions, getters and type names. (`R: Any +
/// Clone + Send + Sync` is rhai's `Variant`, which it does not export.)
#[derive(Default)]
pub(super) struct Topic {
    module: Module,
}

/// The script language's own types: Rust type name → script name (the
/// topics that make them call `named_type` with the same names).
fn custom_types() -> [(&'static str, &'static str); 3] {
    use std::any::type_name;
    [
        (type_name::<super::HandRef>(), "Hand"),
        (type_name::<super::SpaceRef>(), "DesignSpace"),
        (type_name::<super::OptimiserSpec>(), "Optimiser"),
    ]
}

impl Topic {
    /// A function callable as `name(…)` (or `x.name(…)` when its first
    /// parameter is `&mut`).
    pub(super) fn func<A: 'static, const N: usize, const X: bool, R, const F: bool>(
        &mut self,
        name: &str,
        f: impl RhaiNativeFunc<A, N, X, R, F> + Send + Sync + 'static,
    ) where
        R: Any + Clone + Send + Sync,
    {
        let info = Self::params_info::<A, N, X, R, F, _>(&f);
        FuncRegistration::new(name)
            .in_global_namespace()
            .with_params_info(info)
            .set_into_module(&mut self.module, f);
    }

    /// A property `x.prop` of a custom type.
    pub(super) fn getter<A: 'static, const X: bool, R, const F: bool>(
        &mut self,
        prop: &str,
        f: impl RhaiNativeFunc<A, 1, X, R, F> + Send + Sync + 'static,
    ) where
        R: Any + Clone + Send + Sync,
    {
        let info = Self::params_info::<A, 1, X, R, F, _>(&f);
        FuncRegistration::new_getter(prop)
            .with_params_info(info)
            .set_into_module(&mut self.module, f);
    }

    /// The name a custom type has in scripts and their error messages.
    pub(super) fn named_type<T: Any + Clone + Send + Sync>(&mut self, name: &str) {
        self.module.set_custom_type::<T>(name);
    }

    /// The finished module.
    pub(super) fn into_module(self) -> Module {
        self.module
    }

    /// `["_: string", "_: array", "f64"]`: the parameter types and the
    /// return type (unwrapped from its `Result`), as `handopt
    /// script-functions` lists them.
    fn params_info<A: 'static, const N: usize, const X: bool, R: 'static, const F: bool, G>(
        _: &G,
    ) -> Vec<String>
    where
        G: RhaiNativeFunc<A, N, X, R, F>,
    {
        let mut info: Vec<String> = G::param_names()
            .iter()
            .map(|t| format!("_: {}", Self::script_type(t)))
            .collect();
        let ret = G::return_type_name();
        if ret != "()" && !ret.starts_with("core::result::Result<()") {
            info.push(Self::script_type(ret));
        }
        info
    }

    /// A Rust type name as scripts know it.
    fn script_type(t: &str) -> String {
        if let Some(inner) = t.strip_prefix("&mut ") {
            return format!("&mut {}", Self::script_type(inner));
        }
        if let Some(ok) = t
            .strip_prefix("core::result::Result<")
            .and_then(|r| r.rsplit_once(", alloc::boxed::Box<"))
        {
            return Self::script_type(ok.0);
        }
        if let Some((_, name)) = custom_types().iter().find(|(rust, _)| *rust == t) {
            return name.to_string();
        }
        match t {
            "&str" | "alloc::string::String" | "rhai::types::immutable_string::ImmutableString" => {
                "string".into()
            }
            "alloc::vec::Vec<rhai::types::dynamic::Dynamic>" => "array".into(),
            "rhai::types::dynamic::Dynamic" => "Dynamic".into(),
            m if m.starts_with("alloc::collections::btree::map::BTreeMap<") => "map".into(),
            other => other.rsplit("::").next().unwrap_or(other).into(),
        }
    }
}
