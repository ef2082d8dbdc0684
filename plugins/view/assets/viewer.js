// handopt view: draws the data `handopt view` wrote into this page
// (schema handopt-view/1, plugins/view/src/scene.rs). It computes nothing
// of the grasp's own: positions, forces and wrenches are the file's; it
// only builds the meshes, the wrench-space hulls it draws, and plays the
// frames back. A test hook (window.handoptTest, mirrored as JSON in
// #handopt-test) tells a headless browser what it drew.
"use strict";
(() => {
  const data = JSON.parse(document.getElementById("handopt-data").textContent);
  const params = new URLSearchParams(location.search);
  const $ = (id) => document.getElementById(id);
  const V = (a) => new THREE.Vector3(a[0], a[1], a[2]);
  const COLORS = {
    link: 0x9aa3ad, palm: 0xc7ccd1, object: 0x4f8fd6, contact: 0xd62728,
    normal: 0x1f4fbf, model: 0x2b8a3e, engine: 0xe8590c, fixture: 0x7b2cbf,
    cone: 0xd62728, slip: 0xd62728, compliance: 0xf08c00, cap: 0x2b8a3e, diverged: 0x868e96,
  };
  const show = { frames: false, axes: false, cones: true, model: true, engine: true, resist: true, simGws: params.get("gws") === "sim" };
  const state = { grasp: 0, phase: 0, frame: 0, playing: false, played: 0 };

  // --- the three views: the scene and the two wrench-space hulls --------
  function viewport(el, up) {
    const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setClearColor(0xffffff, 1);
    el.appendChild(renderer.domElement);
    const camera = new THREE.PerspectiveCamera(40, 1, 1e-4, 100);
    camera.up.set(up[0], up[1], up[2]);
    const controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.enableDamping = false;
    const scene = new THREE.Scene();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(1, 2, 3);
    scene.add(sun);
    const v = { el, renderer, camera, controls, scene, root: new THREE.Group() };
    scene.add(v.root);
    controls.addEventListener("change", () => render(v));
    return v;
  }
  function resize(v) {
    const w = Math.max(1, v.el.clientWidth), h = Math.max(1, v.el.clientHeight);
    v.renderer.setSize(w, h, false);
    v.camera.aspect = w / h;
    v.camera.updateProjectionMatrix();
  }
  function render(v) { v.renderer.render(v.scene, v.camera); }
  function frameCamera(v, box, dir) {
    const c = box.getCenter(new THREE.Vector3());
    const r = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-3);
    const d = r / Math.sin((v.camera.fov * Math.PI) / 360);
    v.camera.position.copy(c).add(dir.clone().normalize().multiplyScalar(d));
    v.camera.near = d / 100;
    v.camera.far = d * 100;
    v.camera.updateProjectionMatrix();
    v.controls.target.copy(c);
    v.controls.update();
  }
  function clear(g) {
    while (g.children.length) {
      const o = g.children.pop();
      o.traverse((x) => {
        if (x.geometry) x.geometry.dispose();
        if (x.material) x.material.dispose();
      });
    }
  }

  // --- meshes -------------------------------------------------------------
  const mat = (color, o = {}) => new THREE.MeshStandardMaterial({ color, roughness: 0.6, metalness: 0.05, ...o });
  function capsule(a, b, r, color) {
    const d = new THREE.Vector3().subVectors(b, a);
    const m = new THREE.Mesh(new THREE.CapsuleGeometry(r, Math.max(d.length(), 1e-6), 6, 16), mat(color));
    placeCapsule(m, a, b);
    return m;
  }
  function placeCapsule(m, a, b) {
    const d = new THREE.Vector3().subVectors(b, a);
    m.position.addVectors(a, b).multiplyScalar(0.5);
    if (d.length() > 1e-9) m.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.normalize());
  }
  function arrow(from, vec, color, len) {
    const l = len === undefined ? vec.length() : len;
    const head = Math.min(l * 0.3, 0.006);
    return new THREE.ArrowHelper(vec.clone().normalize(), from, l, color, head, head * 0.5);
  }
  // An arrow whose head ends at `at` (a force pushing there).
  function pushArrow(at, f, scale, color) {
    const l = f.length() * scale;
    if (!(l > 1e-6)) return null;
    return arrow(at.clone().sub(f.clone().normalize().multiplyScalar(l)), f, color, l);
  }
  function objectMesh(o) {
    let g;
    if (o.kind === "sphere") g = new THREE.SphereGeometry(o.size[0] / 2, 40, 24);
    else if (o.kind === "cylinder") g = new THREE.CylinderGeometry(o.size[0] / 2, o.size[0] / 2, o.size[1], 48);
    else if (o.kind === "box") g = new THREE.BoxGeometry(o.size[0], o.size[1], o.size[2]);
    const group = new THREE.Group();
    if (g) {
      group.add(new THREE.Mesh(g, mat(COLORS.object, { transparent: true, opacity: 0.45, depthWrite: false })));
      group.add(new THREE.LineSegments(new THREE.EdgesGeometry(g, 30), new THREE.LineBasicMaterial({ color: 0x2a5d99 })));
    } else {
      group.add(new THREE.AxesHelper(0.004));
    }
    group.userData.kind = "object";
    return group;
  }
  function placeObject(obj, o, x, r) {
    const R = new THREE.Matrix4().set(
      o.rotation[0], o.rotation[1], o.rotation[2], 0,
      o.rotation[3], o.rotation[4], o.rotation[5], 0,
      o.rotation[6], o.rotation[7], o.rotation[8], 0,
      0, 0, 0, 1);
    const q0 = new THREE.Quaternion().setFromRotationMatrix(R);
    const dq = r ? new THREE.Quaternion(r[1], r[2], r[3], r[0]) : new THREE.Quaternion();
    obj.quaternion.copy(dq.multiply(q0));
    obj.position.copy(V(x || o.center));
  }
  function cone(p, n, mu, h) {
    const r = mu * h;
    const g = new THREE.ConeGeometry(r, h, 32, 1, true);
    const m = new THREE.Mesh(g, mat(COLORS.cone, { transparent: true, opacity: 0.18, side: THREE.DoubleSide, depthWrite: false }));
    // The cone's apex at the contact, opening outward along −n (where the
    // finger pushes from): forces inside it push within μ of the normal.
    const out = n.clone().negate();
    m.quaternion.setFromUnitVectors(new THREE.Vector3(0, -1, 0), out);
    m.position.copy(p).add(out.multiplyScalar(h / 2));
    return m;
  }

  // three.js draws with WebGL 2: without it (a browser with WebGL turned
  // off, a headless one without a GPU or a software renderer) say so, list
  // what the file holds, and report it as the page's error.
  if (!document.createElement("canvas").getContext("webgl2")) {
    const why = "WebGL 2 is not available in this browser: the 3-D view cannot be drawn (the data is in this file's #handopt-data)";
    $("main").textContent = why;
    $("title").textContent = data.hand;
    for (const g of data.grasps) {
      const d = document.createElement("div");
      d.textContent = `${g.name}: ${g.links.length} links, ${g.contacts.length} contacts, Q_eps ${g.q_eps.toPrecision(4)}` + (g.sim ? `, ${g.sim.engine}: ${g.sim.status}` : "");
      $("panel").appendChild(d);
    }
    window.handoptErrors.push(why);
    window.handoptTest = { schema: data.schema, ready: false, errors: window.handoptErrors.slice() };
    $("handopt-test").textContent = JSON.stringify(window.handoptTest);
    if (params.has("title")) document.title = "handopt-test " + JSON.stringify(window.handoptTest);
    return;
  }

  // --- one grasp ------------------------------------------------------------
  const main = viewport($("main"), [0, 0, 1]);
  const gwsF = viewport($("gws-force"), [0, 0, 1]);
  const gwsT = viewport($("gws-torque"), [0, 0, 1]);
  let current = null; // { links: [mesh], object, dynamic: Group, g, forceScale }

  function sizeOf(g) {
    const box = new THREE.Box3();
    for (const l of g.links) { box.expandByPoint(V(l.a)); box.expandByPoint(V(l.b)); }
    const c = V(g.object.center), r = Math.max(...g.object.size) / 2;
    box.expandByPoint(c.clone().addScalar(r));
    box.expandByPoint(c.clone().addScalar(-r));
    return box;
  }
  // From the object's side of the palm, a little from the side: the
  // fingers, not the back of the hand.
  function viewDirection(g) {
    const d = new THREE.Vector3(1.0, -1.6, 0.9);
    if (!g.palm) return d;
    const pc = new THREE.Vector3();
    for (const p of g.palm) pc.add(V(p));
    pc.multiplyScalar(1 / g.palm.length);
    const n = V(g.object.center).sub(pc);
    if (n.length() < 1e-9) return d;
    return n.normalize().multiplyScalar(2).add(d.normalize());
  }
  function forceScale(g) {
    let fmax = 0;
    const seen = (f) => { fmax = Math.max(fmax, Math.hypot(f[0], f[1], f[2])); };
    for (const c of g.contacts) if (c.force) seen(c.force);
    for (const ph of (g.sim ? g.sim.phases : [])) {
      for (const f of ph.frames) for (let i = 0; i + 5 < f.contacts.length; i += 6) seen(f.contacts.slice(i + 3, i + 6));
    }
    const span = sizeOf(g).getSize(new THREE.Vector3()).length();
    return fmax > 0 ? (0.25 * span) / fmax : 0;
  }

  function buildGrasp(k) {
    const g = data.grasps[k];
    clear(main.root);
    const root = main.root;
    const links = g.links.map((l) => {
      const m = capsule(V(l.a), V(l.b), l.radius_m, COLORS.link);
      m.userData = { kind: "link", name: l.name };
      root.add(m);
      return m;
    });
    if (g.palm) {
      const palm = new THREE.Mesh(new THREE.ConvexGeometry(g.palm.map(V)), mat(COLORS.palm));
      palm.userData.kind = "palm";
      root.add(palm);
    }
    const object = objectMesh(g.object);
    placeObject(object, g.object);
    root.add(object);
    const scale = forceScale(g);
    const planned = new THREE.Group();
    planned.userData.kind = "planned";
    const size = sizeOf(g).getSize(new THREE.Vector3()).length();
    for (const c of g.contacts) {
      const p = V(c.p), n = V(c.n);
      const dot = new THREE.Mesh(new THREE.SphereGeometry(size * 0.006, 12, 8), mat(COLORS.contact));
      dot.position.copy(p);
      dot.userData.kind = "contact";
      planned.add(dot);
      planned.add(arrow(p, n, COLORS.normal, size * 0.08));
      const cn = cone(p, n, g.mu, size * 0.06);
      cn.userData.kind = "cone";
      planned.add(cn);
      if (c.force && scale > 0) {
        const a = pushArrow(p, V(c.force), scale, COLORS.model);
        if (a) { a.userData.kind = "model"; planned.add(a); }
      }
    }
    root.add(planned);
    const extras = new THREE.Group();
    for (const f of g.frames) {
      const m = new THREE.Matrix4().fromArray(f.frame).transpose();
      const ax = new THREE.AxesHelper(size * 0.04);
      ax.applyMatrix4(m);
      ax.userData.kind = "frame";
      extras.add(ax);
    }
    for (const j of g.joints) {
      const a = arrow(V(j.origin), V(j.axis), 0x111111, size * 0.05);
      a.userData.kind = "axis";
      extras.add(a);
    }
    extras.userData.kind = "extras";
    root.add(extras);
    const dynamic = new THREE.Group();
    root.add(dynamic);
    current = { g, links, object, planned, extras, dynamic, scale, size };
    state.grasp = k;
    state.phase = 0;
    state.frame = 0;
    frameCamera(main, sizeOf(g), viewDirection(g));
    buildGws(g);
    panel();
    applyToggles();
    setFrame(g.sim ? lastFrameIndex() : 0);
  }

  function hull(v, pts, color, radius, unit) {
    clear(v.root);
    const ps = pts.map(V);
    const box = new THREE.Box3().setFromPoints(ps.length ? ps : [new THREE.Vector3()]);
    box.expandByPoint(new THREE.Vector3());
    if (ps.length >= 4) {
      try {
        const geo = new THREE.ConvexGeometry(ps);
        v.root.add(new THREE.Mesh(geo, mat(color, { transparent: true, opacity: 0.35, side: THREE.DoubleSide, depthWrite: false })));
        v.root.add(new THREE.LineSegments(new THREE.EdgesGeometry(geo, 1), new THREE.LineBasicMaterial({ color })));
      } catch (e) {
        // Coplanar points (a planar grasp's projection) have no 3-D hull: the points alone.
      }
    }
    const dots = new THREE.Points(new THREE.BufferGeometry().setFromPoints(ps), new THREE.PointsMaterial({ color: 0x333333, size: 3, sizeAttenuation: false }));
    v.root.add(dots);
    const span = box.getSize(new THREE.Vector3()).length();
    v.root.add(new THREE.AxesHelper(span * 0.3));
    if (radius > 0) {
      const s = new THREE.Mesh(new THREE.SphereGeometry(radius, 24, 16), new THREE.MeshBasicMaterial({ color: 0xd62728, wireframe: true }));
      v.root.add(s);
    }
    frameCamera(v, box, new THREE.Vector3(1.2, -1.5, 1.0));
    render(v);
  }
  // The planned wrench space (unit normal forces: what Q_eps scores), or
  // with "simulated wrench space" on, that of a simulated phase's end (its
  // contacts' cones scaled by their normal forces: what the phase's
  // force-weighted q_eps scores).
  function buildGws(g, ph) {
    const w = ph || g;
    hull(gwsF, w.gws_force, 0x1f77b4, w.q_eps);
    hull(gwsT, w.gws_torque, 0x9467bd, w.q_eps);
    current.gws = ph ? ph.name : "planned";
    const n = w.gws_force.length;
    current.gwsPoints = n;
    const what = ph ? `the ${ph.name}'s end in ${g.sim.engine}, force-weighted` : "planned";
    $("gws-force-cap").textContent = `Grasp wrench space (${what}): forces (N), ${n} primitive wrenches`;
    $("gws-torque-cap").textContent = `Torques ÷ ρ = ${(g.torque_scale_m * 1e3).toFixed(1)} mm (N)`;
    const weights = ph ? "each contact's cone scaled by its normal force in the engine" : "unit normal force per contact";
    const none = ph && !n ? " No contact at the phase's end: nothing to draw." : "";
    $("gws-note").innerHTML = `Red sphere: Q<sub>ε</sub> = ${w.q_eps.toPrecision(4)}, the radius of the largest 6-D ball inside the hull, drawn in both projections; ${weights}, μ = ${g.mu}. Axes: x red, y green, z blue.${none}`;
  }
  function gwsFor(pi) {
    const ph = show.simGws && current.g.sim ? phases()[pi] : null;
    if ((ph ? ph.name : "planned") !== current.gws) buildGws(current.g, ph);
  }

  // --- frames -----------------------------------------------------------------
  function phases() { return current.g.sim ? current.g.sim.phases : []; }
  function allFrames() {
    const out = [];
    phases().forEach((ph, i) => ph.frames.forEach((f, j) => out.push([i, j])));
    return out;
  }
  function lastFrameIndex() { return Math.max(0, allFrames().length - 1); }
  function setFrame(k) {
    const seq = allFrames();
    clear(current.dynamic);
    if (!seq.length) { info(null, null); render(main); return; }
    k = Math.max(0, Math.min(seq.length - 1, k));
    state.frame = k;
    const [pi, fi] = seq[k];
    state.phase = pi;
    const ph = phases()[pi], f = ph.frames[fi];
    current.links.forEach((m, i) => {
      const o = 6 * i;
      placeCapsule(m, V(f.links.slice(o, o + 3)), V(f.links.slice(o + 3, o + 6)));
    });
    placeObject(current.object, current.g.object, f.x, f.r);
    if (show.engine && current.scale > 0) {
      for (let i = 0; i + 5 < f.contacts.length; i += 6) {
        const a = pushArrow(V(f.contacts.slice(i, i + 3)), V(f.contacts.slice(i + 3, i + 6)), current.scale, COLORS.engine);
        if (a) { a.userData.kind = "engine"; current.dynamic.add(a); }
      }
      if (f.fixture) {
        const fx = V(f.fixture.slice(0, 3));
        if (fx.length() * current.scale > 1e-4) current.dynamic.add(arrow(V(f.x), fx, COLORS.fixture, fx.length() * current.scale));
      }
    }
    if (show.resist && pi === phases().length - 1 && fi === ph.frames.length - 1) resistArrows(f);
    gwsFor(pi);
    $("slider").max = String(seq.length - 1);
    $("slider").value = String(k);
    $("clock").textContent = `${ph.name} t = ${f.t.toFixed(3)} s (frame ${fi + 1}/${ph.frames.length})`;
    info(ph, f);
    markPhase();
    render(main);
  }
  function resistArrows(f) {
    const r = current.g.sim.resist;
    if (!r) return;
    let max = 0;
    for (const d of r) max = Math.max(max, d.resisted);
    if (!(max > 0)) return;
    const len = current.size * 0.35;
    for (const d of r) {
      const force = V(d.wrench.slice(0, 3)), torque = V(d.wrench.slice(3, 6));
      const dir = force.length() >= torque.length() ? force : torque;
      const l = Math.max((d.resisted / max) * len, len * 0.04);
      const a = arrow(V(f.x), dir, COLORS[d.limit] || COLORS.diverged, l);
      a.userData.kind = "resist";
      if (dir === torque) {
        a.line.material = new THREE.LineDashedMaterial({ color: COLORS[d.limit] || COLORS.diverged, dashSize: l / 8, gapSize: l / 12 });
        a.line.computeLineDistances();
      }
      current.dynamic.add(a);
    }
  }
  function info(ph, f) {
    const g = current.g, lines = [`${data.hand}: ${g.name}`, `planned Q_eps ${g.q_eps.toPrecision(4)}, μ ${g.mu}`];
    if (g.sim) {
      lines.push(`${g.sim.engine}, ${g.sim.effort}: ${g.sim.status}${g.sim.held ? ", held" : ", not held"}`);
      if (ph) lines.push(`${ph.name}: ${ph.status}, ${ph.time_s.toFixed(2)} s, Q_eps ${ph.q_eps.toPrecision(4)}`);
      if (f) lines.push(`object off its pose ${(f.dx * 1e3).toFixed(2)} mm, ${(f.turn * 180 / Math.PI).toFixed(2)}°`);
      if (f && f.fixture) lines.push(`fixture carries ${Math.hypot(...f.fixture.slice(0, 3)).toFixed(3)} N, ${(Math.hypot(...f.fixture.slice(3)) * 1e3).toFixed(2)} N·mm`);
      if (g.sim.resist_reason) lines.push(`resistance: ${g.sim.resist_reason}`);
    } else {
      lines.push("no simulation (handopt view --sim RESULT.json)");
    }
    $("info").textContent = lines.join("\n");
    const s = current.scale;
    const legend = [["contact", "planned contacts, normals, friction cones"]];
    if (s > 0) legend.push(["model", `model forces (${g.model_forces})`]);
    if (g.sim && s > 0) legend.push(["engine", "engine contact forces"], ["fixture", "fixture force (phase 1)"]);
    if (g.sim && g.sim.resist) legend.push(["slip", "resisted: slip"], ["compliance", "compliance"], ["cap", "cap (dashed: torques)"]);
    const bar = s > 0 ? ` · arrows ${(0.01 / s).toPrecision(3)} N per 10 mm` : "";
    $("legend").innerHTML = legend.map(([k, t]) => `<i style="background:#${COLORS[k].toString(16).padStart(6, "0")}"></i>${t}`).join("") + bar;
  }

  // --- the panel ------------------------------------------------------------------
  function panel() {
    const p = $("panel");
    p.innerHTML = "";
    const h = document.createElement("h1");
    h.textContent = data.hand;
    p.appendChild(h);
    const head = (t) => { const e = document.createElement("h2"); e.textContent = t; p.appendChild(e); };
    head("Grasps");
    data.grasps.forEach((g, k) => {
      const b = document.createElement("button");
      b.className = "item" + (k === state.grasp ? " on" : "");
      b.textContent = g.name + (g.sim ? ` — ${g.sim.held ? "held" : g.sim.status}` : "");
      b.onclick = () => { stop(); buildGrasp(k); };
      p.appendChild(b);
    });
    if (current.g.sim) {
      head("Phases");
      phases().forEach((ph, i) => {
        const b = document.createElement("button");
        b.className = "item phase";
        b.dataset.phase = String(i);
        b.textContent = `${ph.name}: ${ph.status} (${ph.frames.length} frames)`;
        b.onclick = () => { stop(); setFrame(allFrames().findIndex(([pi]) => pi === i)); };
        p.appendChild(b);
      });
    }
    const r = current.g.sim && current.g.sim.resist;
    if (r) {
      // The 12 axis directions first (resist::directions' order), then any more.
      const axes = ["+fx", "−fx", "+fy", "−fy", "+fz", "−fz", "+mx", "−mx", "+my", "−my", "+mz", "−mz"];
      head("Resistance (N)");
      r.forEach((d, i) => {
        const e = document.createElement("div");
        e.className = "resist";
        const sw = `<i style="display:inline-block;width:9px;height:9px;margin-right:5px;background:#${(COLORS[d.limit] || COLORS.diverged).toString(16).padStart(6, "0")}"></i>`;
        e.innerHTML = `${sw}${axes[i] || "dir " + (i + 1)} ${d.resisted.toFixed(3)} <span style="color:#777">${d.limit}</span>`;
        p.appendChild(e);
      });
    }
    head("Show");
    const toggles = [["cones", "friction cones"], ["model", "model forces"], ["engine", "engine forces"], ["resist", "resistance"], ["frames", "link frames"], ["axes", "joint axes"]];
    if (current.g.sim) toggles.push(["simGws", "simulated wrench space"]);
    for (const [k, t] of toggles) {
      const l = document.createElement("label");
      const c = document.createElement("input");
      c.type = "checkbox";
      c.checked = show[k];
      c.onchange = () => { show[k] = c.checked; applyToggles(); setFrame(state.frame); };
      l.appendChild(c);
      l.appendChild(document.createTextNode(" " + t));
      p.appendChild(l);
    }
    $("time").className = current.g.sim ? "" : "off";
    setTimeout(resizeAll, 0);
  }
  function markPhase() {
    for (const b of document.querySelectorAll("button.phase")) b.classList.toggle("on", Number(b.dataset.phase) === state.phase);
  }
  function applyToggles() {
    current.planned.traverse((o) => {
      if (o.userData.kind === "cone") o.visible = show.cones;
      if (o.userData.kind === "model") o.visible = show.model;
    });
    current.extras.traverse((o) => {
      if (o.userData.kind === "frame") o.visible = show.frames;
      if (o.userData.kind === "axis") o.visible = show.axes;
    });
  }

  // --- playback -------------------------------------------------------------------
  function stop() { state.playing = false; $("play").textContent = "▶"; }
  function play() {
    if (!current.g.sim) return;
    if (state.frame >= lastFrameIndex()) setFrame(0);
    state.playing = true;
    $("play").textContent = "❚❚";
    // A frame every 33 ms (timers, not animation frames: a headless
    // browser's virtual time runs the former).
    const tick = () => {
      if (!state.playing) return;
      state.played += 1;
      if (state.frame >= lastFrameIndex()) { stop(); report(); return; }
      setFrame(state.frame + 1);
      setTimeout(tick, 33);
    };
    setTimeout(tick, 33);
  }
  $("play").onclick = () => (state.playing ? stop() : play());
  $("slider").oninput = (e) => { stop(); setFrame(Number(e.target.value)); };

  function resizeAll() {
    for (const v of [main, gwsF, gwsT]) { resize(v); render(v); }
  }
  window.addEventListener("resize", resizeAll);

  // --- the test hook -----------------------------------------------------------------
  function count(kind) {
    let n = 0;
    main.root.traverse((o) => { if (o.userData.kind === kind) n += 1; });
    return n;
  }
  function report() {
    const t = {
      schema: data.schema,
      ready: true,
      grasp: current.g.name,
      grasps: data.grasps.length,
      links: count("link"),
      objects: count("object"),
      contacts: count("contact"),
      frames: allFrames().length,
      frame: state.frame,
      gws: current.gws,
      gws_points: current.gwsPoints,
      at_last_frame: state.frame === lastFrameIndex(),
      played: state.played,
      errors: window.handoptErrors.slice(),
    };
    window.handoptTest = t;
    $("handopt-test").textContent = JSON.stringify(t);
    // `?title`: also in the window's title, for a browser that cannot dump
    // its DOM (Firefox under Xvfb: tests/view/run.sh reads it with xwininfo).
    if (params.has("title")) document.title = "handopt-test " + JSON.stringify(t);
  }

  $("title").textContent = data.hand;
  resizeAll();
  const first = data.grasps.findIndex((g) => g.name === params.get("grasp"));
  if (data.grasps.length) {
    buildGrasp(first >= 0 ? first : 0);
    resizeAll();
    if (params.has("play")) play(); else report();
  } else {
    report();
  }
})();
