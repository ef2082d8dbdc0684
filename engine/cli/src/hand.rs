//! `handopt hand validate FILE`, `handopt hand show FILE --grasp NAME --out PICTURE`
//! and `handopt hand export FILE --mjcf OUT.xml`.

use handopt_core::{Design, Error, HandModel};
use handopt_model::TomlHand;
use std::io::Write;
use std::path::{Path, PathBuf};

pub fn validate(file: &Path, out: &mut dyn Write) -> Result<(), Error> {
    let hand = TomlHand::load(file)?;
    let s = &hand.spec;
    let form = match (
        &s.synergies,
        s.tree_file().is_some() && s.tendons.is_empty() && s.actuators.is_empty(),
    ) {
        (Some(_), _) => "synergy form",
        (None, true) => "mimic coupling as synergies",
        (None, false) => "tendon form",
    };
    let fingers = hand
        .body
        .joints
        .iter()
        .map(|j| j.finger)
        .max()
        .map_or(0, |f| f + 1);
    let source = match s.tree_file() {
        Some((u, f)) => format!(
            " ({} {u}: {} links)",
            f.key().to_uppercase(),
            hand.body.tree.links.len()
        ),
        None => String::new(),
    };
    let _ = writeln!(
        out,
        "ok: {}{source} — {fingers} fingers, {} joints, {form}, {} parameters, {} grasps",
        s.name,
        hand.body.joints.len(),
        s.parameters.len(),
        s.grasps.len()
    );
    for g in hand.grasps() {
        let gs = hand.grasp_system(&g, &Design::new())?;
        let scene = hand.scene(&g)?;
        let worst = scene.gaps.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        let status = match gs.analyse() {
            Ok(c) => format!("dim N(G) = {}, dim E = {}", c.dim_null_g, c.e.ncols()),
            Err(sing) => sing.reason(),
        };
        let _ = writeln!(
            out,
            "  {g:<12} {} contacts, largest gap {:.3} mm, {status}",
            gs.n_contacts(),
            worst * 1e3
        );
    }
    Ok(())
}

pub fn show(file: &Path, grasp: &str, picture: &Path, out: &mut dyn Write) -> Result<(), Error> {
    let hand = TomlHand::load(file)?;
    let scene = hand.scene(grasp)?;
    match picture.extension().and_then(|e| e.to_str()) {
        Some("svg") => {}
        _ => {
            return Err(Error::input(
                "--out",
                picture.display().to_string(),
                "a path ending in .svg",
            ));
        }
    }
    let title = format!(
        "{} — grasp {grasp} ({} contacts)",
        hand.spec.name,
        scene.contacts.len()
    );
    crate::write_atomic(picture, crate::picture::svg(&scene, &title).as_bytes())?;
    let _ = writeln!(out, "wrote {}", picture.display());
    Ok(())
}

/// `handopt hand from-urdf FILE.urdf [--out hand.toml]`: a starting hand
/// file; with `--out` its `urdf` line is relative to the file written,
/// else absolute.
pub fn from_urdf(file: &Path, to: Option<&Path>, out: &mut dyn Write) -> Result<(), Error> {
    let tree = handopt_model::urdf::load(file)?;
    starter(file, to, out, "urdf", &|name| {
        handopt_model::urdf::starter(&tree, name)
    })
}

/// `handopt hand from-mjcf FILE.xml [--out hand.toml]`: the same for an
/// MJCF model (its springs and fixed tendons too).
pub fn from_mjcf(file: &Path, to: Option<&Path>, out: &mut dyn Write) -> Result<(), Error> {
    let m = handopt_model::mjcf::load(file)?;
    starter(file, to, out, "mjcf", &|name| {
        handopt_model::mjcf::starter(&m, name)
    })
}

/// Print or write a starting hand file made by `make` from the model's
/// path (absolute when printed, relative to the file written).
fn starter(
    file: &Path,
    to: Option<&Path>,
    out: &mut dyn Write,
    key: &str,
    make: &dyn Fn(&str) -> String,
) -> Result<(), Error> {
    let abs = std::fs::canonicalize(file)
        .map_err(|e| Error::input(file.display().to_string(), "", e.to_string()))?;
    let Some(to) = to else {
        let _ = write!(out, "{}", make(&abs.display().to_string()));
        return Ok(());
    };
    if to.exists() {
        return Err(Error::input(
            "--out",
            to.display().to_string(),
            "a new file: this one exists (handopt does not overwrite a hand file; remove it or choose another name)",
        ));
    }
    let dir = to
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let dir = std::fs::canonicalize(dir).map_err(|e| {
        Error::input(
            "--out",
            to.display().to_string(),
            format!("a path in an existing directory: {e}"),
        )
    })?;
    let rel = relative(&dir, &abs);
    let text = make(&rel.display().to_string());
    crate::write_atomic(to, text.as_bytes())?;
    let _ = writeln!(
        out,
        "wrote {} ({key} = {:?})",
        to.display(),
        rel.display().to_string()
    );
    Ok(())
}

/// `to` relative to directory `from` (both absolute).
fn relative(from: &Path, to: &Path) -> std::path::PathBuf {
    let (f, t): (Vec<_>, Vec<_>) = (from.components().collect(), to.components().collect());
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut p = std::path::PathBuf::new();
    for _ in common..f.len() {
        p.push("..");
    }
    for c in &t[common..] {
        p.push(c);
    }
    p
}

/// `handopt hand frames FILE.urdf|FILE.xml|FILE.toml [--posture JOINT=RAD]... [--json]`: every
/// link's world frame (4 × 4, rows) at a posture; unnamed joints 0, mimic
/// joints follow their drivers.
pub fn frames(
    file: &Path,
    posture: &[String],
    json: bool,
    out: &mut dyn Write,
) -> Result<(), Error> {
    // A hand file (DH or URDF-based) gives its own kinematic tree.
    let is_toml = file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    let is_mjcf = file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    // What an MJCF import skipped (an exported grasp's object, a weld…).
    let mut notes = Vec::new();
    let tree = if is_toml {
        handopt_model::TomlHand::load(file)?.body.tree
    } else if is_mjcf {
        let m = handopt_model::mjcf::load(file)?;
        notes = m.notes;
        m.tree
    } else {
        handopt_model::urdf::load(file)?
    };
    let mut p = std::collections::BTreeMap::new();
    for s in posture {
        let (k, v) = s.split_once('=').ok_or_else(|| {
            Error::input(
                "--posture",
                s,
                "JOINT=RADIANS (metres for a prismatic joint)",
            )
        })?;
        let v: f64 = v.trim().parse().map_err(|_| {
            Error::input(
                "--posture",
                k.trim(),
                format!("a number, got {:?}", v.trim()),
            )
        })?;
        p.insert(k.trim().to_string(), v);
    }
    // A joint no --posture value set (its default, or a mimic following its
    // driver) is outside the limits the file gives it: the file's problem.
    let q = tree.joint_values(&p).map_err(|e| match e {
        Error::Input(mut ps) => {
            for x in &mut ps {
                if x.file == "posture" && !p.contains_key(&x.key) {
                    x.file = file.display().to_string();
                }
            }
            Error::Input(ps)
        }
        e => e,
    })?;
    let f = tree.frames(&q);
    if json {
        let links: Vec<serde_json::Value> = tree
            .links
            .iter()
            .zip(&f)
            .map(|(name, m)| {
                let rows: Vec<Vec<f64>> = (0..4)
                    .map(|r| (0..4).map(|c| m[(r, c)]).collect())
                    .collect();
                serde_json::json!({ "name": name, "frame": rows })
            })
            .collect();
        let doc = serde_json::json!({ "robot": tree.name, "links": links, "notes": notes });
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&doc).expect("serialisable")
        );
    } else {
        let _ = writeln!(
            out,
            "{} ({}): {} links, {} joints",
            tree.name,
            file.display(),
            tree.links.len(),
            tree.joints.len()
        );
        let _ = writeln!(
            out,
            "{:<28} {:>10} {:>10} {:>10}  (m, root frame)",
            "link", "x", "y", "z"
        );
        for (name, m) in tree.links.iter().zip(&f) {
            let _ = writeln!(
                out,
                "{name:<28} {:>10.5} {:>10.5} {:>10.5}",
                m[(0, 3)],
                m[(1, 3)],
                m[(2, 3)]
            );
        }
        for n in &notes {
            let _ = writeln!(out, "note: {n}");
        }
    }
    Ok(())
}

/// `handopt hand export FILE --mjcf OUT.xml [--design D] [--grasp G]`.
/// What `hand export` is asked.
pub struct ExportArgs<'a> {
    pub file: &'a Path,
    pub mjcf: &'a Path,
    pub design: Option<&'a Path>,
    pub grasp: Option<&'a str>,
    pub tendon_force: f64,
    /// Replace an existing file (not one of the hand's sources).
    pub force: bool,
}

pub fn export(a: &ExportArgs, out: &mut dyn Write) -> Result<(), Error> {
    let (file, mjcf) = (a.file, a.mjcf);
    if mjcf.extension().and_then(|e| e.to_str()) != Some("xml") {
        return Err(Error::input(
            "--mjcf",
            mjcf.display().to_string(),
            "a path ending in .xml",
        ));
    }
    let hand = TomlHand::load(file)?;
    let arg = crate::args::DesignArg::load(a.design)?;
    let opts = handopt_sim::SimOptions {
        tendon_force_n: a.tendon_force,
        ..Default::default()
    };
    let xml =
        handopt_sim::mjcf::export(&hand, &arg.design, a.grasp, &opts).map_err(|e| arg.blame(e))?;
    check_target(&hand, file, mjcf, a.force)?;
    crate::write_atomic(mjcf, xml.as_bytes())?;
    let _ = writeln!(out, "wrote {}", mjcf.display());
    Ok(())
}

/// An export never overwrites the hand's own sources (its file, and the
/// URDF or MJCF its kinematics come from: the hand would no longer load),
/// nor any existing file without `--force`.
fn check_target(hand: &TomlHand, file: &Path, target: &Path, force: bool) -> Result<(), Error> {
    let canon = |p: &Path| std::fs::canonicalize(p).ok();
    let sources: Vec<PathBuf> = std::iter::once(file.to_path_buf())
        .chain(
            hand.spec
                .tree_file()
                .map(|(name, _)| file.parent().unwrap_or(Path::new(".")).join(name)),
        )
        .collect();
    let t = canon(target);
    if t.is_some() && sources.iter().any(|s| canon(s) == t) {
        return Err(Error::input(
            "--mjcf",
            target.display().to_string(),
            "a file other than the hand's own sources (this is the hand file or the model its kinematics come from: the hand would no longer load)",
        ));
    }
    if target.exists() && !force {
        return Err(Error::input(
            "--mjcf",
            target.display().to_string(),
            "a new file: this one exists (replace it with --force)",
        ));
    }
    Ok(())
}
