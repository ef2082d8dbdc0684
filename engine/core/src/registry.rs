//! One registry mapping ids to factories. Built-in plugins fill it with an
//! explicit `register(&mut Registry)` call each; loaded plugins add to it.

use crate::Error;
use crate::input::InputFile;
use crate::traits::{HandModel, Optimiser, QualityMetric};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// Where a registered entry came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Provenance {
    /// Compiled into handopt, from the named crate.
    BuiltIn(&'static str),
    /// Loaded from a dynamic library.
    Library {
        /// Path of the library.
        path: String,
        /// SDK version the plugin was built with.
        sdk: String,
    },
}

impl std::fmt::Display for Provenance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Provenance::BuiltIn(c) => write!(f, "built-in ({c})"),
            Provenance::Library { path, sdk } => write!(f, "{path} (SDK {sdk})"),
        }
    }
}

/// Loads a hand model from a file of one schema.
pub type HandLoader = fn(&InputFile) -> Result<Box<dyn HandModel>, Error>;
/// Makes an optimiser from its JSON configuration and the design space.
pub type OptimiserFactory =
    fn(&serde_json::Value, &crate::DesignSpace) -> Result<Box<dyn Optimiser>, Error>;

/// What a run may ask of an optimiser beyond ask/tell, declared when it is
/// registered (so no caller matches on its name).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Capabilities {
    /// Its designs are fixed in advance, so `run --shard K/N` can split them.
    pub shardable: bool,
    /// It varies one variable at a time around a base point: a run writes
    /// the sensitivity table and plot.
    pub sweep: bool,
}

/// A design tool: from a design's grasps of one hand and a JSON map of
/// options to a JSON report (e.g. `preload`: the optimal spring pre-loads).
/// Scripts call each as `name(hand, design, opts)`.
pub type GraspTool =
    fn(&[crate::GraspSystem], &serde_json::Value) -> Result<serde_json::Value, Error>;

/// A hand tool: needs the hand file itself, not only its grasp systems
/// (e.g. `simulate`: the closing simulation of one grasp). From the file,
/// a grasp, a design and a JSON map of options to a JSON report. Scripts
/// call each as `name(hand, grasp, design, opts)`.
pub type HandTool = fn(
    &std::path::Path,
    &str,
    &crate::Design,
    &serde_json::Value,
) -> Result<serde_json::Value, Error>;

/// A registered metric.
#[derive(Clone)]
pub struct MetricEntry {
    /// The metric.
    pub metric: Arc<dyn QualityMetric>,
    /// Where it came from.
    pub provenance: Provenance,
}

impl MetricEntry {
    /// Evaluate through the registry: the parameters are checked first
    /// ([`MetricParams::validate`](crate::MetricParams::validate): every
    /// physics key in range, f_min < f_max) and a non-finite value is an
    /// error naming the metric, never a number passed on. Every caller
    /// (eval, bench, scripts, the compare panel) goes this way.
    pub fn evaluate(
        &self,
        grasp: &crate::GraspSystem,
        params: &crate::MetricParams,
    ) -> Result<crate::MetricValue, Error> {
        params.validate()?;
        let v = self.metric.evaluate(grasp, params)?;
        if !v.value.is_finite() {
            return Err(Error::Failed(format!(
                "metric {} gave a non-finite value ({})",
                self.metric.id(),
                v.value
            )));
        }
        Ok(v)
    }
}

/// The one registry.
#[derive(Default, Clone)]
pub struct Registry {
    metrics: BTreeMap<String, MetricEntry>,
    hand_loaders: BTreeMap<String, HandLoader>,
    optimisers: BTreeMap<String, (OptimiserFactory, Capabilities)>,
    tools: BTreeMap<String, GraspTool>,
    hand_tools: BTreeMap<String, HandTool>,
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Register a metric under its id. A later registration of the same id is refused.
    pub fn add_metric(
        &mut self,
        metric: Arc<dyn QualityMetric>,
        provenance: Provenance,
    ) -> Result<(), Error> {
        let id = metric.id().to_string();
        if let Some(old) = self.metrics.get(&id) {
            return Err(Error::Failed(format!(
                "metric id {id:?} from {provenance} is already registered by {}",
                old.provenance
            )));
        }
        self.metrics.insert(id, MetricEntry { metric, provenance });
        Ok(())
    }

    /// Register a hand loader for a file schema (`handopt-hand/1`, ...).
    pub fn add_hand_loader(&mut self, schema: &str, loader: HandLoader) {
        self.hand_loaders.insert(schema.to_string(), loader);
    }

    /// Register an optimiser factory (no capabilities beyond ask/tell).
    pub fn add_optimiser(&mut self, name: &str, factory: OptimiserFactory) {
        self.add_optimiser_with(name, factory, Capabilities::default());
    }

    /// Register an optimiser factory with its capabilities.
    pub fn add_optimiser_with(
        &mut self,
        name: &str,
        factory: OptimiserFactory,
        caps: Capabilities,
    ) {
        self.optimisers.insert(name.to_string(), (factory, caps));
    }

    /// A metric by id.
    pub fn metric(&self, id: &str) -> Result<&MetricEntry, Error> {
        self.metrics.get(id).ok_or_else(|| Error::Unknown {
            kind: "metric",
            id: id.into(),
            known: self.metrics.keys().cloned().collect::<Vec<_>>().join(", "),
        })
    }

    /// All metrics, by id.
    pub fn metrics(&self) -> impl Iterator<Item = (&String, &MetricEntry)> {
        self.metrics.iter()
    }

    /// The loader for a schema.
    pub fn hand_loader(&self, schema: &str) -> Result<HandLoader, Error> {
        self.hand_loaders
            .get(schema)
            .copied()
            .ok_or_else(|| Error::Unknown {
                kind: "file schema",
                id: schema.into(),
                known: self
                    .hand_loaders
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Load any hand, linearised-grasp or contact-set file by its schema.
    pub fn load_hand(&self, path: &Path) -> Result<Box<dyn HandModel>, Error> {
        let f = InputFile::read(path)?;
        let loader = self.hand_loader(&f.schema).map_err(|e| match e {
            Error::Unknown { known, .. } => Error::input(
                f.name(),
                "schema",
                format!("one of {known}, got {:?}", f.schema),
            ),
            e => e,
        })?;
        loader(&f)
    }

    /// Schemas with a loader.
    pub fn schemas(&self) -> Vec<String> {
        self.hand_loaders.keys().cloned().collect()
    }

    /// Register a design tool.
    pub fn add_tool(&mut self, name: &str, tool: GraspTool) {
        self.tools.insert(name.into(), tool);
    }

    /// The design tools by name.
    pub fn tools(&self) -> impl Iterator<Item = (&String, &GraspTool)> {
        self.tools.iter()
    }

    /// Register a hand tool.
    pub fn add_hand_tool(&mut self, name: &str, tool: HandTool) {
        self.hand_tools.insert(name.into(), tool);
    }

    /// The hand tools by name.
    pub fn hand_tools(&self) -> impl Iterator<Item = (&String, &HandTool)> {
        self.hand_tools.iter()
    }

    /// The registered optimiser names (scripts get one constructor each).
    pub fn optimiser_names(&self) -> Vec<String> {
        self.optimisers.keys().cloned().collect()
    }

    /// An optimiser factory by name.
    pub fn optimiser(&self, name: &str) -> Result<OptimiserFactory, Error> {
        self.optimiser_entry(name).map(|e| e.0)
    }

    /// What an optimiser can do, by name.
    pub fn optimiser_capabilities(&self, name: &str) -> Result<Capabilities, Error> {
        self.optimiser_entry(name).map(|e| e.1)
    }

    fn optimiser_entry(&self, name: &str) -> Result<(OptimiserFactory, Capabilities), Error> {
        self.optimisers
            .get(name)
            .copied()
            .ok_or_else(|| Error::Unknown {
                kind: "optimiser",
                id: name.into(),
                known: self
                    .optimisers
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}
