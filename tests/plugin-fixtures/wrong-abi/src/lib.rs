//! A plugin whose descriptor declares ABI version 99.

use handopt_plugin::{Grasp, PluginMetric};

/// A metric that would be fine, in the wrong ABI.
pub struct One;

impl PluginMetric for One {
    const ID: &'static std::ffi::CStr = c"one";
    const DESCRIPTION: &'static std::ffi::CStr = c"always 1";
    fn create(_: &str) -> Result<Self, String> {
        Ok(One)
    }
    fn evaluate(&self, _: &Grasp<'_>) -> Result<f64, String> {
        Ok(1.0)
    }
}

handopt_plugin::export_metric!(@abi 99, handopt_plugin_v1, "wrong-abi", One);
