//! `load_hand`, `load_design` (both confined to the script's folder and the project) and a hand's getters.

use super::*;

/// `load_hand` (confined to the script's folder and the project) and a hand's getters.
pub(super) fn module(
    registry: Arc<Registry>,
    dir: PathBuf,
    roots: Vec<PathBuf>,
    inputs: Arc<Mutex<Vec<String>>>,
) -> Module {
    let mut t = Topic::default();
    // Hands.
    t.named_type::<HandRef>("Hand");
    // A file below the script's folder or the project, recorded as an input
    // (a resumed run checks it is unchanged).
    let confined = {
        let inputs = inputs.clone();
        Arc::new(move |call: &str, p: &str| -> Rhai<PathBuf> {
            let full = dir.join(p);
            let canon = full
                .canonicalize()
                .map_err(|x| format!("{call}(\"{p}\"): {}: {x}", full.display()))?;
            if !roots.iter().any(|r| canon.starts_with(r)) {
                let below: Vec<String> = roots.iter().map(|r| r.display().to_string()).collect();
                return err(format!(
                    "{call}(\"{p}\"): scripts may only read files below {}",
                    below.join(" or ")
                ));
            }
            inputs
                .lock()
                .expect("inputs")
                .push(canon.display().to_string());
            Ok(canon)
        })
    };
    {
        let confined = confined.clone();
        t.func("load_hand", move |p: &str| -> Rhai<HandRef> {
            let canon = confined("load_hand", p)?;
            let model = registry
                .load_hand(&canon)
                .map_err(|x| format!("load_hand(\"{p}\"): {x}"))?;
            Ok(HandRef {
                model: Arc::from(model),
                path: p.to_string(),
                file: canon,
            })
        });
    }
    // A design file (TOML or JSON table of parameter = value) as a map.
    t.func("load_design", move |p: &str| -> Rhai<Map> {
        let canon = confined("load_design", p)?;
        let d = Design::load(&canon).map_err(|x| format!("load_design(\"{p}\"): {x}"))?;
        Ok(design_map(&d))
    });
    t.getter("name", |h: &mut HandRef| h.model.name().to_string());
    t.getter("path", |h: &mut HandRef| h.path.clone());
    t.func("grasps", |h: &mut HandRef| -> Array {
        h.model.grasps().into_iter().map(Dynamic::from).collect()
    });
    t.into_module()
}
