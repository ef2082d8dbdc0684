//! MJCF hands: a MuJoCo model's bodies, joints and collision
//! primitives as handopt's kinematic tree, its fixed tendons and springs
//! for a starting hand file.
//!
//! Read: `<include>` (files relative to the main file's folder, as MuJoCo
//! reads them; a cycle is refused), `<compiler angle eulerseq>`,
//! `<default>` classes with their nesting, `class` and `childclass`;
//! bodies with `pos` and `quat`/`euler`/`axisangle`/`xyaxes`/`zaxis`;
//! `hinge` and `slide` joints (`pos`, `axis`, `range`, `ref`, `stiffness`,
//! `springref`, `damping`; several joints in one body are a chain, each
//! about its own anchor, as MuJoCo composes them); primitive collision
//! geoms (sphere, capsule, cylinder, box; `fromto`); mesh geoms that
//! collide are kept as meshes (named as unsupported where a grasp uses
//! them); fixed tendons; joint `equality` couplings (→ mimic joints).
//! Visual-only geoms (contype = conaffinity = 0), other geom types, spatial
//! tendons and other equalities are skipped, each with a note. A free or
//! ball joint is refused, naming the element and its line.
//!
//! The world body is the root link `world`; each body is a link of its
//! name (a body with a joint off its origin also gets the link
//! `<body>:<joint>` at the joint's anchor).

use crate::tree::{Collision, Motion, Shape, Tree, TreeJoint, compose};
use handopt_core::Error;
use nalgebra::{Matrix3, Matrix4, Rotation3, Unit, UnitQuaternion, Vector3};
use roxmltree::{Document, Node};
use std::cell::RefCell;
mod vocabulary;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The deepest `<include>` nesting read.
const MAX_INCLUDE_DEPTH: usize = 16;

/// The most elements a model may have once its includes are expanded:
/// an include bomb (2.5 KB of files, each including the next ten times,
/// eight deep) expands to 10⁸ and never answered; the bundled and Menagerie
/// hands have a few thousand.
const MAX_EXPANDED_ELEMENTS: f64 = 1e6;

/// A joint's passive properties (the starting hand file's springs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Passive {
    /// Joint stiffness (N·m/rad or N/m).
    pub stiffness: f64,
    /// The spring's rest value (rad or m): the pre-load is −springref.
    pub springref: f64,
    /// Damping (N·m·s/rad).
    pub damping: f64,
}

/// A fixed tendon: (joint, coefficient) pairs.
#[derive(Clone, Debug, PartialEq)]
pub struct Tendon {
    /// Its name.
    pub name: String,
    /// Joint name and coefficient (the moment arm, m).
    pub coefs: Vec<(String, f64)>,
}

/// A position servo on a joint (`<position joint kp>`): a direct drive.
#[derive(Clone, Debug, PartialEq)]
pub struct Servo {
    /// Its name.
    pub name: String,
    /// The joint it drives.
    pub joint: String,
    /// Its stiffness kp (N·m/rad).
    pub kp: f64,
}

/// An MJCF model as handopt reads it.
#[derive(Clone, Debug)]
pub struct Mjcf {
    /// The kinematic tree.
    pub tree: Tree,
    /// Passive properties by joint name.
    pub passive: BTreeMap<String, Passive>,
    /// Fixed tendons.
    pub tendons: Vec<Tendon>,
    /// Position servos on joints.
    pub servos: Vec<Servo>,
    /// What was skipped, and why.
    pub notes: Vec<String>,
}

/// The files of one model: the main file and its includes.
struct Files {
    paths: Vec<PathBuf>,
    texts: Vec<String>,
}

/// A model file's text, checked as the URDF importer checks its files;
/// problems are blamed on `file` at `key` (the including file and line).
fn read(path: &Path, file: &str, key: &str) -> Result<String, Error> {
    crate::urdf::read_model_text(path, file, key, "MJCF")
}

impl Files {
    /// Read `main` and every file it includes, recursively.
    fn load(main: &Path) -> Result<Files, Error> {
        let mut f = Files {
            paths: vec![main.to_path_buf()],
            texts: vec![read(main, &main.display().to_string(), "")?],
        };
        let dir = main.parent().unwrap_or(Path::new(".")).to_path_buf();
        f.includes(0, &dir, &mut vec![canonical(main)])?;
        f.check_expanded_size(&dir)?;
        Ok(f)
    }

    /// The elements of the model with every include expanded in place
    /// (each occurrence counts: an included file's elements as many times as
    /// it is included), counted without expanding, refused past
    /// [`MAX_EXPANDED_ELEMENTS`].
    fn check_expanded_size(&self, dir: &Path) -> Result<(), Error> {
        let canon: Vec<PathBuf> = self.paths.iter().map(|p| canonical(p)).collect();
        let mut own = Vec::new();
        let mut included = Vec::new();
        for (p, t) in self.paths.iter().zip(&self.texts) {
            let doc = parse(p, t)?;
            let (mut n, mut inc) = (0.0, Vec::new());
            for e in doc.descendants().filter(|e| e.is_element()) {
                if e.has_tag_name("include") {
                    let c = canonical(&dir.join(e.attribute("file").unwrap_or("")));
                    inc.extend(canon.iter().position(|q| *q == c));
                } else {
                    n += 1.0;
                }
            }
            own.push(n);
            included.push(inc);
        }
        // The includes form no cycle (checked as they were read).
        fn size(i: usize, own: &[f64], inc: &[Vec<usize>], memo: &mut [Option<f64>]) -> f64 {
            if let Some(s) = memo[i] {
                return s;
            }
            let s = own[i] + inc[i].iter().map(|&d| size(d, own, inc, memo)).sum::<f64>();
            memo[i] = Some(s);
            s
        }
        let total = size(0, &own, &included, &mut vec![None; own.len()]);
        if total > MAX_EXPANDED_ELEMENTS {
            return Err(Error::input(
                self.paths[0].display().to_string(),
                "",
                format!(
                    "an MJCF model of at most {MAX_EXPANDED_ELEMENTS:e} elements once its includes are expanded, got {total:.2e}"
                ),
            ));
        }
        Ok(())
    }

    fn includes(&mut self, i: usize, dir: &Path, stack: &mut Vec<PathBuf>) -> Result<(), Error> {
        let found: Vec<(String, usize)> = {
            let doc = parse(&self.paths[i], &self.texts[i])?;
            doc.descendants()
                .filter(|n| n.has_tag_name("include"))
                .map(|n| (n.attribute("file").unwrap_or("").to_string(), line(&doc, n)))
                .collect()
        };
        for (file, at) in found {
            let here = self.paths[i].display().to_string();
            let key = format!("line {at}, <include file=\"{file}\">");
            if file.is_empty() {
                return Err(Error::input(here, key, "a file attribute"));
            }
            let p = dir.join(&file);
            let c = canonical(&p);
            if stack.contains(&c) || stack.len() > MAX_INCLUDE_DEPTH {
                return Err(Error::input(
                    here,
                    key,
                    "an include that does not include itself (a cycle, or more than 16 deep)",
                ));
            }
            if self.paths.iter().any(|q| canonical(q) == c) {
                continue;
            }
            let text = read(&p, &here, &key)?;
            self.paths.push(p);
            self.texts.push(text);
            stack.push(c);
            self.includes(self.paths.len() - 1, dir, stack)?;
            stack.pop();
        }
        Ok(())
    }
}

fn canonical(p: &Path) -> PathBuf {
    p.canonicalize().unwrap_or_else(|_| p.to_path_buf())
}

fn parse<'a>(path: &Path, text: &'a str) -> Result<Document<'a>, Error> {
    // The walk over the bodies recurses: a nesting as deep as 100,000
    // bodies overflowed the stack. A URDF's limit holds.
    crate::urdf::xml_depth_within(text, crate::urdf::MAX_XML_DEPTH).map_err(|m| {
        let m = m.replace(
            "(a URDF nests 3 or 4)",
            "(a hand's bodies nest a few levels per finger)",
        );
        Error::input(
            path.display().to_string(),
            "",
            format!("an MJCF model: {m}"),
        )
    })?;
    Document::parse(text).map_err(|e| {
        Error::input(
            path.display().to_string(),
            format!("line {}", e.pos().row),
            format!("well-formed XML: {e}"),
        )
    })
}

fn line(doc: &Document, n: Node) -> usize {
    doc.text_pos_at(n.range().start).row as usize
}

/// Class → (parent class, element → attribute → value).
type Defaults = BTreeMap<String, (Option<String>, BTreeMap<String, BTreeMap<String, String>>)>;

/// The parsed documents, the compiler's settings, the default classes.
struct Model<'d, 'i> {
    docs: &'d [Document<'i>],
    paths: &'d [PathBuf],
    degrees: bool,
    eulerseq: [u8; 3],
    defaults: Defaults,
    notes: RefCell<Vec<String>>,
}

/// An element with the document it is in.
#[derive(Clone, Copy)]
struct El<'d, 'i> {
    doc: usize,
    node: Node<'d, 'i>,
}

impl<'d, 'i> Model<'d, 'i> {
    fn note(&self, n: String) {
        self.notes.borrow_mut().push(n);
    }

    /// `node`'s element children, `<include>`s replaced by the included
    /// files' top-level elements.
    fn children(&self, e: El<'d, 'i>) -> Vec<El<'d, 'i>> {
        let mut out = Vec::new();
        for n in e.node.children().filter(|n| n.is_element()) {
            if n.has_tag_name("include") {
                let file = n.attribute("file").unwrap_or("");
                let dir = self.paths[0].parent().unwrap_or(Path::new("."));
                let c = canonical(&dir.join(file));
                if let Some(d) = self.paths.iter().position(|p| canonical(p) == c) {
                    let root = self.docs[d].root_element();
                    out.extend(self.children(El { doc: d, node: root }));
                }
            } else {
                out.push(El {
                    doc: e.doc,
                    node: n,
                });
            }
        }
        out
    }

    fn file(&self, e: El) -> String {
        self.paths[e.doc].display().to_string()
    }

    /// `line N, <tag name="…">` for messages.
    fn at(&self, e: El) -> String {
        let l = line(&self.docs[e.doc], e.node);
        match e.node.attribute("name") {
            Some(n) => format!("line {l}, <{} name=\"{n}\">", e.node.tag_name().name()),
            None => format!("line {l}, <{}>", e.node.tag_name().name()),
        }
    }

    fn bad(&self, e: El, m: impl Into<String>) -> Error {
        Error::input(self.file(e), self.at(e), m)
    }

    /// An attribute: the element's own, else its class's default (up the
    /// class nesting).
    fn attr(&self, e: El, class: &str, key: &str) -> Option<String> {
        if let Some(v) = e.node.attribute(key) {
            return Some(v.to_string());
        }
        let tag = e.node.tag_name().name();
        let mut c = Some(e.node.attribute("class").unwrap_or(class).to_string());
        while let Some(name) = c {
            let (parent, attrs) = self.defaults.get(&name)?;
            if let Some(v) = attrs.get(tag).and_then(|a| a.get(key)) {
                return Some(v.clone());
            }
            c = parent.clone();
        }
        None
    }

    /// The element's `class` (or `childclass`) is a default class of the model.
    /// `Err` for a name MuJoCo's grammar does not have: an attribute of an
    /// element the import reads, or an element where only `allowed` may
    /// be (`&[]`: any).
    fn known_names(&self, e: El, parent: &str) -> Result<(), Error> {
        let tag = e.node.tag_name().name();
        if let Some(attrs) = vocabulary::attributes(tag, parent) {
            if let Some(a) = e.node.attributes().find(|a| !attrs.contains(&a.name())) {
                return Err(self.bad(
                    e,
                    format!(
                        "an attribute MuJoCo knows for <{tag}>, got {:?} (MuJoCo refuses the file too)",
                        a.name()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `Err` when `e`'s tag is not among `allowed` in its place.
    fn known_element(&self, e: El, place: &str, allowed: &[&str]) -> Result<(), Error> {
        let tag = e.node.tag_name().name();
        if allowed.contains(&tag) {
            return Ok(());
        }
        Err(self.bad(
            e,
            format!(
                "an element MuJoCo knows in {place} ({}), got <{tag}>",
                allowed.join(", ")
            ),
        ))
    }

    fn known_class(&self, e: El) -> Result<(), Error> {
        for key in ["class", "childclass"] {
            if let Some(c) = e.node.attribute(key) {
                if !self.defaults.contains_key(c) {
                    let known: Vec<&str> = self.defaults.keys().map(String::as_str).collect();
                    return Err(self.bad(
                        e,
                        format!(
                            "{key}: a default class of the model ({}), got {c:?}",
                            known.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn nums(&self, e: El, class: &str, key: &str, n: usize) -> Result<Option<Vec<f64>>, Error> {
        let Some(v) = self.attr(e, class, key) else {
            return Ok(None);
        };
        let x: Result<Vec<f64>, _> = v.split_whitespace().map(str::parse::<f64>).collect();
        match x {
            Ok(x) if x.len() >= n && x.iter().all(|v| v.is_finite()) => Ok(Some(x)),
            _ => Err(self.bad(e, format!("{key}: {n} finite numbers, got {v:?}"))),
        }
    }

    fn angle(&self, a: f64) -> f64 {
        if self.degrees { a.to_radians() } else { a }
    }

    /// Lengths (m) of a hand: each within ±100 m, as a URDF's origins
    /// (`urdf::MAX_ORIGIN_M`: 1e154 m made the manipulability volume run
    /// for ever).
    fn lengths(&self, e: El, class: &str, key: &str, n: usize) -> Result<Option<Vec<f64>>, Error> {
        let v = self.nums(e, class, key, n)?;
        if let Some(x) = &v {
            if x.iter().any(|x| x.abs() > crate::urdf::MAX_ORIGIN_M) {
                return Err(self.bad(
                    e,
                    format!(
                        "{key}: lengths within ±{} m, got {x:?}",
                        crate::urdf::MAX_ORIGIN_M
                    ),
                ));
            }
        }
        Ok(v)
    }

    /// An element's frame in its parent's: `pos` and one orientation.
    fn frame(&self, e: El, class: &str) -> Result<Matrix4<f64>, Error> {
        let p = self.lengths(e, class, "pos", 3)?.unwrap_or(vec![0.0; 3]);
        let r = self.orientation(e, class)?;
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        m[(0, 3)] = p[0];
        m[(1, 3)] = p[1];
        m[(2, 3)] = p[2];
        Ok(m)
    }

    fn orientation(&self, e: El, class: &str) -> Result<Matrix3<f64>, Error> {
        if let Some(q) = self.nums(e, class, "quat", 4)? {
            let q = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
            // Scaled by its largest component first (as MuJoCo normalises
            // any non-zero quaternion): 1e155 components do not overflow.
            let m = q.coords.amax();
            if !(m.is_finite() && m > 0.0) {
                return Err(self.bad(e, "quat: a non-zero quaternion"));
            }
            return Ok(UnitQuaternion::from_quaternion(q / m)
                .to_rotation_matrix()
                .into_inner());
        }
        if let Some(a) = self.nums(e, class, "axisangle", 4)? {
            let axis = unit(&a[..3]).ok_or_else(|| self.bad(e, "axisangle: a non-zero axis"))?;
            return Ok(Rotation3::from_axis_angle(&axis, self.angle(a[3])).into_inner());
        }
        if let Some(a) = self.nums(e, class, "euler", 3)? {
            let mut r = Matrix3::identity();
            for (k, &c) in self.eulerseq.iter().enumerate() {
                let axis = match c.to_ascii_lowercase() {
                    b'x' => Vector3::x_axis(),
                    b'y' => Vector3::y_axis(),
                    _ => Vector3::z_axis(),
                };
                let step = Rotation3::from_axis_angle(&axis, self.angle(a[k])).into_inner();
                // Lower case: about the rotated axes (intrinsic); upper case:
                // about the fixed ones (extrinsic).
                r = if c.is_ascii_lowercase() {
                    r * step
                } else {
                    step * r
                };
            }
            return Ok(r);
        }
        if let Some(a) = self.nums(e, class, "xyaxes", 6)? {
            let x = unit(&a[..3]).ok_or_else(|| self.bad(e, "xyaxes: a non-zero x axis"))?;
            let y0 = unit(&a[3..])
                .ok_or_else(|| self.bad(e, "xyaxes: a non-zero y axis"))?
                .into_inner();
            let y = Unit::try_new(y0 - x.into_inner() * x.dot(&y0), 1e-9)
                .ok_or_else(|| self.bad(e, "xyaxes: a y axis not along x"))?;
            let z = x.cross(&y);
            return Ok(Matrix3::from_columns(&[x.into_inner(), y.into_inner(), z]));
        }
        if let Some(a) = self.nums(e, class, "zaxis", 3)? {
            let z = unit(&a).ok_or_else(|| self.bad(e, "zaxis: a non-zero axis"))?;
            return Ok(UnitQuaternion::rotation_between(&Vector3::z(), &z)
                .unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                })
                .to_rotation_matrix()
                .into_inner());
        }
        Ok(Matrix3::identity())
    }
}

fn unit(a: &[f64]) -> Option<Unit<Vector3<f64>>> {
    crate::kinematics::unit_axis([a[0], a[1], a[2]])
}

fn translation(p: Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m[(0, 3)] = p.x;
    m[(1, 3)] = p.y;
    m[(2, 3)] = p.z;
    m
}

/// What the walk over the bodies builds.
#[derive(Default)]
struct Built {
    links: Vec<String>,
    joints: Vec<TreeJoint>,
    collisions: Vec<Vec<Collision>>,
    passive: BTreeMap<String, Passive>,
    /// Joint name → its tree joint.
    joint_names: BTreeMap<String, usize>,
    /// Each tree joint's `ref` (rad or m): where MuJoCo's joint
    /// equalities measure from.
    refs: BTreeMap<usize, f64>,
    /// The names the model gives its bodies and joints: a name handopt
    /// makes for an unnamed one avoids them.
    named: (BTreeSet<String>, BTreeSet<String>),
}

impl Built {
    /// `base`, else `base_2`, `base_3`, …: the first no body (`joint` false)
    /// or joint of the model is named, nor one already made.
    fn fresh(&self, base: String, joint: bool) -> String {
        let taken = |n: &String| {
            if joint {
                self.named.1.contains(n) || self.joint_names.contains_key(n)
            } else {
                self.named.0.contains(n) || self.links.contains(n)
            }
        };
        std::iter::once(base.clone())
            .chain((2..).map(|k| format!("{base}_{k}")))
            .find(|n| !taken(n))
            .expect("an unbounded supply of names")
    }

    fn link(&mut self, name: String) -> usize {
        self.links.push(name);
        self.collisions.push(Vec::new());
        self.links.len() - 1
    }
}

/// Load an MJCF file (and its includes).
pub fn load(path: &Path) -> Result<Mjcf, Error> {
    let files = Files::load(path)?;
    let mut docs = Vec::with_capacity(files.texts.len());
    for (p, t) in files.paths.iter().zip(&files.texts) {
        docs.push(parse(p, t)?);
    }
    let root = El {
        doc: 0,
        node: docs[0].root_element(),
    };
    let file = path.display().to_string();
    if !root.node.has_tag_name("mujoco") {
        return Err(Error::input(
            file,
            "line 1",
            format!(
                "an MJCF model (<mujoco>), got <{}>",
                root.node.tag_name().name()
            ),
        ));
    }
    let mut m = Model {
        docs: &docs,
        paths: &files.paths,
        degrees: true,
        eulerseq: *b"xyz",
        defaults: BTreeMap::new(),
        notes: RefCell::new(Vec::new()),
    };
    let name = root.node.attribute("model").unwrap_or("mjcf").to_string();
    let top = m.children(root);
    for e in &top {
        m.known_element(*e, "<mujoco>", vocabulary::SECTIONS)?;
        m.known_names(*e, "mujoco")?;
        if e.node.has_tag_name("compiler") {
            compiler(&mut m, *e)?;
        }
    }
    for e in &top {
        if e.node.has_tag_name("default") {
            defaults(&mut m, *e, None)?;
        }
    }
    let mut b = Built {
        named: named(&m, &top),
        ..Default::default()
    };
    let world = b.link("world".into());
    debug_assert_eq!(world, WORLD);
    for e in top.iter().filter(|e| e.node.has_tag_name("worldbody")) {
        body_contents(&m, &mut b, *e, world, "main")?;
    }
    let mut tendons = Vec::new();
    for e in top.iter().filter(|e| e.node.has_tag_name("tendon")) {
        tendon_section(&m, *e, &b, &mut tendons)?;
    }
    for e in top.iter().filter(|e| e.node.has_tag_name("equality")) {
        equality_section(&m, *e, &mut b)?;
    }
    let mut servos = Vec::new();
    for e in top.iter().filter(|e| e.node.has_tag_name("actuator")) {
        actuator_section(&m, *e, &b, &mut servos)?;
    }
    let tree = Tree::new(&file, &name, b.links, b.joints, b.collisions)?;
    Ok(Mjcf {
        tree,
        passive: b.passive,
        tendons,
        servos,
        notes: m.notes.into_inner(),
    })
}

fn compiler(m: &mut Model, e: El) -> Result<(), Error> {
    if let Some(a) = e.node.attribute("angle") {
        m.degrees = match a {
            "degree" => true,
            "radian" => false,
            _ => return Err(m.bad(e, format!("angle: \"degree\" or \"radian\", got {a:?}"))),
        };
    }
    if let Some(s) = e.node.attribute("eulerseq") {
        let b = s.as_bytes();
        if b.len() != 3 || !b.iter().all(|c| b"xyzXYZ".contains(c)) {
            return Err(m.bad(e, format!("eulerseq: three of x, y, z, X, Y, Z, got {s:?}")));
        }
        m.eulerseq = [b[0], b[1], b[2]];
    }
    Ok(())
}

/// A `<default>` and its nested classes; the top one is class `main`.
fn defaults<'d, 'i>(
    m: &mut Model<'d, 'i>,
    e: El<'d, 'i>,
    parent: Option<&str>,
) -> Result<(), Error> {
    let class = match (e.node.attribute("class"), parent) {
        (Some(c), _) => c.to_string(),
        (None, None) => "main".to_string(),
        (None, Some(_)) => {
            return Err(m.bad(e, "a class attribute (a nested default names its class)"));
        }
    };
    let mut attrs: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let kids = m.children(e);
    for k in &kids {
        if k.node.has_tag_name("default") {
            continue;
        }
        m.known_names(*k, "default")?;
        let a = attrs
            .entry(k.node.tag_name().name().to_string())
            .or_default();
        for at in k.node.attributes() {
            a.insert(at.name().to_string(), at.value().to_string());
        }
    }
    let entry = m
        .defaults
        .entry(class.clone())
        .or_insert((parent.map(str::to_string), BTreeMap::new()));
    for (tag, a) in attrs {
        entry.1.entry(tag).or_default().extend(a);
    }
    for k in kids.iter().filter(|k| k.node.has_tag_name("default")) {
        defaults(m, *k, Some(&class))?;
    }
    Ok(())
}

/// The names of the model's bodies and of its joints (a walk without
/// recursion: bodies nest 10⁵ deep in the tests).
fn named(m: &Model, top: &[El]) -> (BTreeSet<String>, BTreeSet<String>) {
    let (mut bodies, mut joints) = (BTreeSet::new(), BTreeSet::new());
    let mut stack: Vec<El> = top
        .iter()
        .filter(|e| e.node.has_tag_name("worldbody"))
        .copied()
        .collect();
    while let Some(e) = stack.pop() {
        for k in m.children(e) {
            let name = k.node.attribute("name").map(str::to_string);
            match k.node.tag_name().name() {
                "body" => {
                    bodies.extend(name);
                    stack.push(k);
                }
                "joint" | "freejoint" => joints.extend(name),
                _ => {}
            }
        }
    }
    (bodies, joints)
}

/// The world's link (the first built).
const WORLD: usize = 0;

/// Whether a body moves freely: a `<freejoint>` or a joint of type free.
fn free_body(e: El) -> bool {
    e.node.children().any(|k| {
        k.has_tag_name("freejoint")
            || (k.has_tag_name("joint") && k.attribute("type") == Some("free"))
    })
}

/// The geoms and child bodies of a body (or of the world body) on `link`.
fn body_contents<'d, 'i>(
    m: &Model<'d, 'i>,
    b: &mut Built,
    e: El<'d, 'i>,
    link: usize,
    class: &str,
) -> Result<(), Error> {
    m.known_class(e)?;
    let class = e.node.attribute("childclass").unwrap_or(class).to_string();
    for k in m.children(e) {
        m.known_element(k, "a body", vocabulary::BODY_CHILDREN)?;
        m.known_names(k, "body")?;
        if matches!(k.node.tag_name().name(), "geom" | "joint" | "body") {
            m.known_class(k)?;
        }
        match k.node.tag_name().name() {
            "geom" => {
                if let Some(c) = geom(m, k, &class)? {
                    b.collisions[link].push(c);
                }
            }
            // A free body at the top is an object, not the hand (handopt's
            // own export writes a grasp's object so): skipped, with a note.
            "body" if link == WORLD && free_body(k) => {
                let at = m.at(k);
                m.note(format!(
                    "{at}: a free body (an object, not the hand), skipped"
                ));
            }
            // A mocap body is moved by its user, not by the hand (handopt's
            // export writes a held object's fixed twin so): skipped too.
            "body" if link == WORLD && k.node.attribute("mocap") == Some("true") => {
                let at = m.at(k);
                m.note(format!(
                    "{at}: a mocap body (moved by its user, not the hand), skipped"
                ));
            }
            "body" => body(m, b, k, link, &class)?,
            "frame" => {
                return Err(m.bad(
                    k,
                    "bodies and geoms directly in their body (<frame> is not read)",
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// A body: its link, the joints that move it from `parent`, its contents.
fn body<'d, 'i>(
    m: &Model<'d, 'i>,
    b: &mut Built,
    e: El<'d, 'i>,
    parent: usize,
    class: &str,
) -> Result<(), Error> {
    let name = match e.node.attribute("name") {
        Some(n) => n.to_string(),
        None => b.fresh(format!("body{}", b.links.len()), false),
    };
    if b.links.contains(&name) {
        return Err(m.bad(e, "a body name used once"));
    }
    // A body's own pose takes no defaults; its joints and geoms take its childclass.
    let inner = e.node.attribute("childclass").unwrap_or(class).to_string();
    let origin = m.frame(e, "")?;
    let joints: Vec<El> = m
        .children(e)
        .into_iter()
        .filter(|k| k.node.has_tag_name("joint") || k.node.has_tag_name("freejoint"))
        .collect();
    let mut from = parent;
    let mut offset = origin;
    for (i, j) in joints.iter().enumerate() {
        let jname = match j.node.attribute("name") {
            Some(n) => n.to_string(),
            None => b.fresh(format!("{name}_joint"), true),
        };
        let (tj, anchor, reference) = joint(m, *j, &inner, jname, from, offset)?;
        let last = i + 1 == joints.len();
        let child = if last && anchor.norm() == 0.0 {
            b.link(name.clone())
        } else {
            b.link(format!("{name}:{}", tj.name))
        };
        if b.joint_names
            .insert(tj.name.clone(), b.joints.len())
            .is_some()
        {
            return Err(m.bad(
                *j,
                "a joint name used once (postures and hand files name joints)",
            ));
        }
        b.passive.insert(tj.name.clone(), passive(m, *j, &inner)?);
        b.refs.insert(b.joints.len(), reference);
        b.joints.push(TreeJoint { child, ..tj });
        from = child;
        offset = translation(-anchor);
    }
    let link = if b.links.last() == Some(&name) && !joints.is_empty() {
        b.links.len() - 1
    } else {
        let l = b.link(name.clone());
        b.joints.push(TreeJoint {
            name: format!("{name}:fixed"),
            motion: Motion::Fixed,
            parent: from,
            child: l,
            origin: offset,
            axis: Vector3::z_axis(),
            limits: None,
            mimic: None,
        });
        l
    };
    body_contents(m, b, e, link, &inner)
}

/// One joint: the tree joint from `parent` (its child set by the caller),
/// its anchor in the body's frame and its `ref` (rad or m).
fn joint(
    m: &Model,
    e: El,
    class: &str,
    name: String,
    parent: usize,
    offset: Matrix4<f64>,
) -> Result<(TreeJoint, Vector3<f64>, f64), Error> {
    let kind = if e.node.has_tag_name("freejoint") {
        "free".to_string()
    } else {
        m.attr(e, class, "type").unwrap_or("hinge".into())
    };
    let motion = match kind.as_str() {
        "hinge" => Motion::Rotation,
        "slide" => Motion::Translation,
        other => {
            return Err(m.bad(
                e,
                format!(
                    "a hinge or slide joint (a hand's joints turn or slide), got type {other:?}"
                ),
            ));
        }
    };
    let p = m.lengths(e, class, "pos", 3)?.unwrap_or(vec![0.0; 3]);
    let anchor = Vector3::new(p[0], p[1], p[2]);
    let a = m.nums(e, class, "axis", 3)?.unwrap_or(vec![0.0, 0.0, 1.0]);
    let axis = unit(&a).ok_or_else(|| m.bad(e, "axis: a non-zero axis"))?;
    let range = m.nums(e, class, "range", 2)?;
    let limited = m.attr(e, class, "limited").unwrap_or("auto".into());
    let limits = match (limited.as_str(), range) {
        ("false", _) | ("auto", None) => None,
        (_, Some(r)) => {
            let conv = |x: f64| {
                if motion == Motion::Rotation {
                    m.angle(x)
                } else {
                    x
                }
            };
            let (lo, hi) = (conv(r[0]), conv(r[1]));
            if lo > hi {
                return Err(m.bad(e, format!("range: lower ≤ upper, got {} {}", r[0], r[1])));
            }
            Some((lo, hi))
        }
        ("true", None) => return Err(m.bad(e, "a range (limited=\"true\")")),
        (other, _) => return Err(m.bad(e, format!("limited: true, false or auto, got {other:?}"))),
    };
    // MuJoCo's `ref`: the value at which the body sits as written, so the
    // motion from there is q − ref (about the same axis: a fixed turn or
    // shift before it).
    // Bounded as a frame is: a slide's within ±100 m (1e154 m put links
    // past every limit unchecked), a hinge's within ±100 rad.
    let reference = if motion == Motion::Rotation {
        let r = m.angle(m.nums(e, class, "ref", 1)?.map_or(0.0, |v| v[0]));
        if r.abs() > crate::urdf::MAX_RPY_RAD {
            return Err(m.bad(
                e,
                format!("ref: an angle within ±{} rad", crate::urdf::MAX_RPY_RAD),
            ));
        }
        r
    } else {
        m.lengths(e, class, "ref", 1)?.map_or(0.0, |v| v[0])
    };
    let mut origin = compose(&offset, &translation(anchor));
    if reference != 0.0 {
        let back = if motion == Motion::Rotation {
            let mut r = Matrix4::identity();
            let rot = Rotation3::from_axis_angle(&axis, -reference);
            r.fixed_view_mut::<3, 3>(0, 0).copy_from(rot.matrix());
            r
        } else {
            translation(-axis.into_inner() * reference)
        };
        origin = compose(&origin, &back);
    }
    Ok((
        TreeJoint {
            name,
            motion,
            parent,
            child: parent,
            origin,
            axis,
            limits,
            mimic: None,
        },
        anchor,
        reference,
    ))
}

fn passive(m: &Model, e: El, class: &str) -> Result<Passive, Error> {
    let one =
        |key: &str| -> Result<f64, Error> { Ok(m.nums(e, class, key, 1)?.map_or(0.0, |v| v[0])) };
    let hinge = m.attr(e, class, "type").is_none_or(|t| t == "hinge");
    let springref = one("springref")?;
    Ok(Passive {
        stiffness: one("stiffness")?,
        springref: if hinge { m.angle(springref) } else { springref },
        damping: one("damping")?,
    })
}

/// A collision geom in its body's frame (`None`: skipped, with a note).
fn geom(m: &Model, e: El, class: &str) -> Result<Option<Collision>, Error> {
    let kind = m.attr(e, class, "type").unwrap_or("sphere".into());
    let flag = |k: &str| {
        m.attr(e, class, k)
            .map_or(Ok(1), |v| v.trim().parse::<i64>())
    };
    let (ct, ca) = (flag("contype"), flag("conaffinity"));
    let (Ok(ct), Ok(ca)) = (ct, ca) else {
        return Err(m.bad(e, "contype and conaffinity: integers"));
    };
    let label = m.at(e);
    if ct == 0 && ca == 0 {
        m.note(format!(
            "{label}: visual only (contype = conaffinity = 0), skipped"
        ));
        return Ok(None);
    }
    let size = m.lengths(e, class, "size", 1)?.unwrap_or(vec![0.0; 3]);
    let fromto = m.lengths(e, class, "fromto", 6)?;
    let mut origin = m.frame(e, class)?;
    let mut half = size.get(1).copied().unwrap_or(0.0);
    if let Some(f) = &fromto {
        let (a, c) = (
            Vector3::new(f[0], f[1], f[2]),
            Vector3::new(f[3], f[4], f[5]),
        );
        let d = c - a;
        half = d.norm() / 2.0;
        let r = UnitQuaternion::rotation_between(&Vector3::z(), &d)
            .unwrap_or_else(UnitQuaternion::identity)
            .to_rotation_matrix()
            .into_inner();
        origin = translation((a + c) / 2.0);
        origin.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    }
    let need = |n: usize| -> Result<(), Error> {
        if size.len() < n || size[..n].iter().any(|v| *v <= 0.0) {
            return Err(m.bad(e, format!("size: {n} positive numbers for a {kind}")));
        }
        Ok(())
    };
    let shape = match kind.as_str() {
        "sphere" => {
            need(1)?;
            Shape::Sphere { radius: size[0] }
        }
        "capsule" | "cylinder" => {
            if fromto.is_none() {
                need(2)?;
            } else {
                need(1)?;
            }
            let (radius, length) = (size[0], 2.0 * half);
            if kind == "capsule" {
                Shape::Capsule { radius, length }
            } else {
                Shape::Cylinder { radius, length }
            }
        }
        "box" => {
            need(3)?;
            Shape::Box {
                half: Vector3::new(size[0], size[1], size[2]),
            }
        }
        "mesh" => Shape::Mesh {
            file: m.attr(e, class, "mesh").unwrap_or_default(),
        },
        other => {
            m.note(format!(
                "{label}: a {other} geom, skipped (not a hand link's shape)"
            ));
            return Ok(None);
        }
    };
    Ok(Some(Collision { origin, shape }))
}

fn tendon_section<'d, 'i>(
    m: &Model<'d, 'i>,
    e: El<'d, 'i>,
    b: &Built,
    out: &mut Vec<Tendon>,
) -> Result<(), Error> {
    for t in m.children(e) {
        if !t.node.has_tag_name("fixed") {
            let l = m.at(t);
            m.note(format!("{l}: only fixed tendons are read, skipped"));
            continue;
        }
        let name = t
            .node
            .attribute("name")
            .map(str::to_string)
            .unwrap_or_else(|| format!("tendon{}", out.len()));
        if out.iter().any(|o| o.name == name) {
            return Err(m.bad(t, "a tendon name used once"));
        }
        m.known_names(t, "tendon")?;
        let mut coefs = Vec::new();
        for j in m
            .children(t)
            .into_iter()
            .filter(|j| j.node.has_tag_name("joint"))
        {
            m.known_names(j, "fixed")?;
            let jn = j.node.attribute("joint").unwrap_or("");
            if !b.joint_names.contains_key(jn) {
                return Err(m.bad(
                    j,
                    format!("joint: a hinge or slide joint of the model, got {jn:?}"),
                ));
            }
            let c = m.nums(j, "main", "coef", 1)?.map_or(1.0, |v| v[0]);
            coefs.push((jn.to_string(), c));
        }
        out.push(Tendon { name, coefs });
    }
    Ok(())
}

/// The `<actuator>` section: position servos on joints are read (a hand's
/// direct drives); a motor on a tendon is the tendon's (read with it);
/// anything else is skipped with a note.
fn actuator_section<'d, 'i>(
    m: &Model<'d, 'i>,
    e: El<'d, 'i>,
    b: &Built,
    out: &mut Vec<Servo>,
) -> Result<(), Error> {
    for a in m.children(e) {
        let tag = a.node.tag_name().name();
        let joint = a.node.attribute("joint");
        m.known_names(a, "actuator")?;
        match (tag, joint) {
            ("position", Some(jn)) => {
                if !b.joint_names.contains_key(jn) {
                    return Err(m.bad(
                        a,
                        format!("joint: a hinge or slide joint of the model, got {jn:?}"),
                    ));
                }
                let kp = m.nums(a, "main", "kp", 1)?.map_or(1.0, |v| v[0]);
                if !(kp.is_finite() && kp > 0.0) {
                    return Err(m.bad(a, format!("kp: a stiffness > 0, got {kp}")));
                }
                let name = a
                    .node
                    .attribute("name")
                    .map_or_else(|| format!("{jn}_servo"), str::to_string);
                out.push(Servo {
                    name,
                    joint: jn.to_string(),
                    kp,
                });
            }
            ("motor", None) if a.node.attribute("tendon").is_some() => {}
            _ => {
                let l = m.at(a);
                m.note(format!(
                    "{l}: only position servos on joints and motors on tendons are read, skipped"
                ));
            }
        }
    }
    Ok(())
}

fn equality_section<'d, 'i>(m: &Model<'d, 'i>, e: El<'d, 'i>, b: &mut Built) -> Result<(), Error> {
    for q in m.children(e) {
        if !q.node.has_tag_name("joint") {
            let l = m.at(q);
            m.note(format!("{l}: only joint couplings are read, skipped"));
            continue;
        }
        m.known_names(q, "equality")?;
        let find = |k: &str| -> Result<usize, Error> {
            let n = q.node.attribute(k).unwrap_or("");
            b.joint_names.get(n).copied().ok_or_else(|| {
                m.bad(
                    q,
                    format!("{k}: a hinge or slide joint of the model, got {n:?}"),
                )
            })
        };
        let (j1, j2) = (find("joint1")?, find("joint2")?);
        let c = m
            .nums(q, "main", "polycoef", 5)?
            .unwrap_or(vec![0.0, 1.0, 0.0, 0.0, 0.0]);
        if c[2..].iter().any(|x| *x != 0.0) {
            return Err(m.bad(
                q,
                "polycoef: a linear coupling (its last three coefficients 0)",
            ));
        }
        // MuJoCo measures both joints from their refs: q1 − ref1 =
        // c0 + c1 (q2 − ref2).
        let (r1, r2) = (b.refs[&j1], b.refs[&j2]);
        b.joints[j1].mimic = Some((j2, c[1], r1 + c[0] - c[1] * r2));
    }
    Ok(())
}

/// A starting hand file for an MJCF model (`handopt hand from-mjcf`): the
/// URDF starter's layout (`crate::urdf::starter`) with the `mjcf` line,
/// each joint's spring (`stiffness` → `spring_nm_per_rad`, `springref` →
/// the pre-load −springref) and the radius of its link's first round geom,
/// and the fixed tendons as `[[tendons]]` (their coefficients the pulley
/// radii; then the actuation is the tendons', not the mimic coupling).
pub fn starter(m: &Mjcf, file: &str) -> String {
    use crate::urdf::{toml_key, toml_string};
    use std::fmt::Write;
    let mut t = crate::urdf::starter(&m.tree, file)
        .replacen("`handopt hand from-urdf`", "`handopt hand from-mjcf`", 1)
        .replacen(" from its URDF\"", " from its MJCF\"", 1)
        .replacen(
            &format!("urdf = {}", toml_string(file)),
            &format!("mjcf = {}", toml_string(file)),
            1,
        )
        .replace("# continuous in the URDF", "# unlimited in the MJCF");
    for j in m.tree.joints.iter().filter(|j| j.motion != Motion::Fixed) {
        let head = format!(
            "[joints.{}]\nstiffness_nm_per_rad = 1.0\n",
            toml_key(&j.name)
        );
        let mut extra = String::new();
        if let Some(p) = m.passive.get(&j.name).filter(|p| p.stiffness > 0.0) {
            let pre = -p.springref + 0.0;
            let _ = writeln!(extra, "spring_nm_per_rad = {}", p.stiffness);
            let _ = writeln!(extra, "preload_rad = {pre}");
            if !(0.0..=0.8).contains(&pre) {
                let _ = writeln!(
                    extra,
                    "preload_bounds_rad = [{}, {}]",
                    pre.min(0.0),
                    pre.max(0.8)
                );
            }
        }
        // The link it moves: its child, or through fixed joints (a joint
        // off its body's origin) the body's own link.
        let mut links = vec![j.child];
        let mut k = 0;
        while k < links.len() {
            let l = links[k];
            links.extend(
                m.tree
                    .joints
                    .iter()
                    .filter(|c| c.parent == l && c.motion == Motion::Fixed)
                    .map(|c| c.child),
            );
            k += 1;
        }
        let round = links
            .iter()
            .flat_map(|&l| &m.tree.collisions[l])
            .find_map(|c| match c.shape {
                Shape::Capsule { radius, .. }
                | Shape::Cylinder { radius, .. }
                | Shape::Sphere { radius } => Some(radius),
                _ => None,
            });
        if let Some(r) = round {
            let _ = writeln!(extra, "link_radius_m = {r}");
        }
        t = t.replacen(&head, &format!("{head}{extra}"), 1);
    }
    if !m.tendons.is_empty() {
        t = t.replacen(
            "# Mimic joints are rigid synergies (one per driver) of this stiffness.\ndrive_stiffness_nm_per_rad = 1.0\n",
            "",
            1,
        );
        for tendon in &m.tendons {
            // handopt's tendons flex their joints (radii > 0): a negative
            // coefficient (usual in MuJoCo for the other side) is left out,
            // said in a note.
            let (flex, other): (Vec<_>, Vec<_>) = tendon.coefs.iter().partition(|(_, c)| *c > 0.0);
            for (j, c) in &other {
                let _ = writeln!(
                    t,
                    "\n# note: tendon {}: joint {j} coefficient {c} (not a flexing pulley radius), left out",
                    tendon.name
                );
            }
            if flex.is_empty() {
                continue;
            }
            let radii: Vec<String> = flex
                .iter()
                .map(|(j, c)| format!("{} = {c}", toml_key(j)))
                .collect();
            let _ = writeln!(
                t,
                "\n[[tendons]]\nname = {}\nstiffness_n_per_m = 10000.0\nradii_m = {{ {} }}",
                toml_string(&tendon.name),
                radii.join(", ")
            );
        }
    }
    for sv in &m.servos {
        let _ = writeln!(
            t,
            "\n[[actuators]]\nname = {}\njoint = {}\nstiffness_nm_per_rad = {}",
            toml_string(&sv.name),
            toml_string(&sv.joint),
            sv.kp
        );
    }
    for n in &m.notes {
        let _ = writeln!(t, "# note: {n}");
    }
    t
}
