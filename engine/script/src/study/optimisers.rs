//! One constructor per registered optimiser, and `optimiser(name, config)`.

use super::*;

/// One constructor per registered optimiser (the registry is the one list), and `optimiser(name, config)`.
pub(super) fn register_optimisers(e: &mut Engine, registry: &Registry) {
    let optimisers = registry.optimiser_names();
    // Optimisers.
    e.register_type_with_name::<OptimiserSpec>("Optimiser");
    // One constructor per registered optimiser: the registry is the one list.
    for name in optimisers {
        let n2 = name.clone();
        e.register_fn(&name, move |cfg: Map| OptimiserSpec {
            name: n2.clone(),
            config: to_json(&Dynamic::from_map(cfg)),
        });
        let n3 = name.clone();
        e.register_fn(&name, move || OptimiserSpec {
            name: n3.clone(),
            config: Value::Object(Default::default()),
        });
    }
    e.register_fn("optimiser", |name: &str, cfg: Map| OptimiserSpec {
        name: name.into(),
        config: to_json(&Dynamic::from_map(cfg)),
    });
}
