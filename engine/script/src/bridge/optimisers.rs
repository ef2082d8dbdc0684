//! One constructor per registered optimiser, and `optimiser(name, config)`.

use super::*;

/// One constructor per registered optimiser (the registry is the one list), and `optimiser(name, config)`.
pub(super) fn module(registry: &Registry) -> Module {
    let mut t = Topic::default();
    let optimisers = registry.optimiser_names();
    // Optimisers.
    t.named_type::<OptimiserSpec>("Optimiser");
    // One constructor per registered optimiser: the registry is the one list.
    for name in optimisers {
        let n2 = name.clone();
        t.func(&name, move |cfg: Map| OptimiserSpec {
            name: n2.clone(),
            config: to_json(&Dynamic::from_map(cfg)),
        });
        let n3 = name.clone();
        t.func(&name, move || OptimiserSpec {
            name: n3.clone(),
            config: Value::Object(Default::default()),
        });
    }
    t.func("optimiser", |name: &str, cfg: Map| OptimiserSpec {
        name: name.into(),
        config: to_json(&Dynamic::from_map(cfg)),
    });
    t.into_module()
}
