//! A plugin with one good metric and three that fail: a constructor error,
//! a panic in evaluate, and a NaN result.

use handopt_plugin::{Grasp, PluginMetric};

/// Number of contacts: fine.
pub struct Contacts;
/// Its constructor fails.
pub struct CtorFails;
/// Panics in evaluate.
pub struct Panics;
/// Returns NaN.
pub struct ReturnsNan;

impl PluginMetric for Contacts {
    const ID: &'static std::ffi::CStr = c"fixture_contacts";
    const DESCRIPTION: &'static std::ffi::CStr = c"number of contacts";
    fn create(_: &str) -> Result<Self, String> {
        Ok(Contacts)
    }
    fn evaluate(&self, g: &Grasp<'_>) -> Result<f64, String> {
        Ok(g.n_contacts() as f64)
    }
}

impl PluginMetric for CtorFails {
    const ID: &'static std::ffi::CStr = c"fixture_ctor_fails";
    const DESCRIPTION: &'static std::ffi::CStr = c"never constructed";
    fn create(_: &str) -> Result<Self, String> {
        Err("no licence file found".into())
    }
    fn evaluate(&self, _: &Grasp<'_>) -> Result<f64, String> {
        Ok(0.0)
    }
}

impl PluginMetric for Panics {
    const ID: &'static std::ffi::CStr = c"fixture_panics";
    const DESCRIPTION: &'static std::ffi::CStr = c"panics";
    fn create(_: &str) -> Result<Self, String> {
        Ok(Panics)
    }
    fn evaluate(&self, g: &Grasp<'_>) -> Result<f64, String> {
        // Out of range: the SDK's bounds check panics, the SDK catches it.
        Ok(g.g().get(99, 0))
    }
}

impl PluginMetric for ReturnsNan {
    const ID: &'static std::ffi::CStr = c"fixture_nan";
    const DESCRIPTION: &'static std::ffi::CStr = c"returns NaN";
    fn create(_: &str) -> Result<Self, String> {
        Ok(ReturnsNan)
    }
    fn evaluate(&self, _: &Grasp<'_>) -> Result<f64, String> {
        Ok(f64::NAN)
    }
}

handopt_plugin::export_metric!("misbehaving", Contacts, CtorFails, Panics, ReturnsNan);
