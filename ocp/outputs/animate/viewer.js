// The animation of a nominal in MeshCat's viewer (three.js, orbit camera): see ocp/outputs/animate/html.py.
// Reads the scene embedded in <script id="ocp-scene" type="application/json"> and draws, per
// sample: the arms' links (cylinders from joint frame to joint frame) and joints, or their meshes
// where the URDF has them, the node frames as axes, the object as its equivalent ellipsoid, the
// connections and the contact-force arrows; once: the floor, pedestals and labels (OcpParts,
// viewer_parts.js).  All data are in the world frame, z up, m and N.
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("ocp-scene").textContent);
  const THREE = MeshCat.THREE;
  const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  const S = D.t.length;
  const COLORS = [0x1f77b4, 0x2ca02c, 0x9467bd, 0xff7f0e, 0x8c564b, 0x17becf];
  const Y_AXIS = new THREE.Vector3(0, 1, 0);
  const size = D.size;
  const linkRadius = 0.012 * size, jointRadius = 0.022 * size;
  const geometries = OcpParts.meshGeometries(THREE, D);
  const meshed = (arm) => D.arm_meshes[arm] !== undefined;

  function material(color, ghost) {
    return new THREE.MeshLambertMaterial({
      color: color, transparent: ghost, opacity: ghost ? 0.3 : 1.0, depthWrite: !ghost });
  }

  function matrixOf(m16) {  // row-major 4x4 -> THREE.Matrix4
    const m = new THREE.Matrix4();
    m.set.apply(m, m16);
    return m;
  }

  function placeSegment(mesh, a, b) {
    const pa = new THREE.Vector3().fromArray(a), pb = new THREE.Vector3().fromArray(b);
    const d = new THREE.Vector3().subVectors(pb, pa);
    const len = d.length();
    mesh.visible = len > 1e-9;
    if (!mesh.visible) return;
    mesh.position.addVectors(pa, pb).multiplyScalar(0.5);
    mesh.quaternion.setFromUnitVectors(Y_AXIS, d.divideScalar(len));
    mesh.scale.set(1, len, 1);
  }

  // One drawn motion (the nominal, or a simulation with the nominal as a ghost).
  function buildLayer(layer, li) {
    const ghost = layer.ghost;
    const root = "ocp/" + layer.name;
    const parts = { arms: {}, nodes: {}, lines: {} };
    D.arms.forEach((arm, ai) => {
      const color = COLORS[ai % COLORS.length];
      const pts0 = layer.links[arm][0];
      const group = new THREE.Group();
      const links = [], joints = [];
      for (let i = 0; i + 1 < pts0.length; i++) {
        const m = new THREE.Mesh(new THREE.CylinderGeometry(linkRadius, linkRadius, 1, 12),
                                 material(color, ghost));
        group.add(m); links.push(m);
      }
      for (let i = 1; i + 2 < pts0.length; i++) {
        const j = new THREE.Mesh(new THREE.SphereGeometry(jointRadius, 16, 12), material(0x444444, ghost));
        group.add(j); joints.push(j);
      }
      viewer.set_object((root + "/" + arm + "/links").split("/"), group);
      let meshes = null, poses = null;
      if (meshed(arm)) {  // the meshes drawn; the sticks stay in the panel, hidden
        meshes = OcpParts.armMeshes(THREE, viewer, root, arm, geometries, D.arm_meshes[arm], color, ghost);
        poses = OcpParts.decodeArray(layer.meshes[arm], Float32Array);
        viewer.set_property((root + "/" + arm + "/links").split("/"), "visible", false);
      }
      const axes = new THREE.AxesHelper(0.1 * size);
      axes.matrixAutoUpdate = false;
      viewer.set_object((root + "/" + arm + "/tool").split("/"), axes);
      parts.arms[arm] = { links: links, joints: joints, axes: axes, meshes: meshes, poses: poses };
    });
    D.nodes.forEach((node) => {
      let mesh;
      if (node === D.object.name) {
        mesh = new THREE.Mesh(new THREE.SphereGeometry(1, 32, 24),
          new THREE.MeshLambertMaterial({ color: 0xe0a040, transparent: true,
                                          opacity: ghost ? 0.12 : 0.4, depthWrite: false }));
      } else {
        mesh = new THREE.Mesh(new THREE.SphereGeometry(0.6 * jointRadius, 12, 8), material(0x000000, ghost));
      }
      mesh.matrixAutoUpdate = false;
      viewer.set_object((root + "/nodes/" + node).split("/"), mesh);
      parts.nodes[node] = mesh;
    });
    D.contacts.forEach((c) => {
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.Float32BufferAttribute([0, 0, 0, 0, 0, 0], 3));
      const line = new THREE.Line(g, new THREE.LineBasicMaterial({
        color: 0x555555, transparent: ghost, opacity: ghost ? 0.3 : 1.0 }));
      line.frustumCulled = false;
      viewer.set_object((root + "/connections/" + c).split("/"), line);
      parts.lines[c] = line;
    });
    return parts;
  }

  // A force arrow: a shaft and a cone along the group's y axis, drawn over the translucent object.
  function arrow() {
    const mat = new THREE.MeshLambertMaterial({ color: 0xee0000, depthTest: false });
    const shaft = new THREE.Mesh(new THREE.CylinderGeometry(0.5, 0.5, 1, 10), mat);
    const head = new THREE.Mesh(new THREE.ConeGeometry(1, 1, 14), mat);
    const g = new THREE.Group();
    shaft.renderOrder = head.renderOrder = 10;
    g.add(shaft); g.add(head);
    g.userData = { shaft: shaft, head: head };
    return g;
  }

  function placeArrow(g, origin, f, len) {
    g.visible = len > 1e-6;
    if (!g.visible) return;
    const headLen = Math.min(0.3 * len, 0.05 * size), r = 0.006 * size;
    g.position.fromArray(origin);
    g.quaternion.setFromUnitVectors(Y_AXIS, f.clone().normalize());
    g.userData.shaft.scale.set(2 * r, len - headLen, 2 * r);
    g.userData.shaft.position.set(0, 0.5 * (len - headLen), 0);
    g.userData.head.scale.set(2.5 * r, headLen, 2.5 * r);
    g.userData.head.position.set(0, len - 0.5 * headLen, 0);
  }

  function buildForces() {
    const arrows = {};
    D.contacts.forEach((c) => {
      const a = arrow();
      viewer.set_object(["ocp", "forces", c], a);
      arrows[c] = a;
    });
    return arrows;
  }

  const layers = D.layers.map(buildLayer);
  const arrows = buildForces();
  const shape = matrixOf(D.object.shape);

  function show(k) {
    D.layers.forEach((layer, li) => {
      const parts = layers[li];
      D.arms.forEach((arm) => {
        const pts = layer.links[arm][k], p = parts.arms[arm];
        p.links.forEach((m, i) => placeSegment(m, pts[i], pts[i + 1]));
        p.joints.forEach((j, i) => j.position.fromArray(pts[i + 1]));
        if (p.meshes) OcpParts.placeMeshes(p.meshes, p.poses, k);
        p.axes.matrix.copy(matrixOf(layer.tool[arm][k]));
        p.axes.matrixWorldNeedsUpdate = true;
      });
      D.nodes.forEach((node) => {
        const m = matrixOf(layer.nodes[node][k]);
        parts.nodes[node].matrix.copy(node === D.object.name ? m.multiply(shape) : m);
        parts.nodes[node].matrixWorldNeedsUpdate = true;
      });
      const o = layer.nodes[D.object.name][k];
      D.contacts.forEach((c) => {
        const n = layer.nodes[c][k], pos = parts.lines[c].geometry.attributes.position;
        pos.setXYZ(0, o[3], o[7], o[11]);
        pos.setXYZ(1, n[3], n[7], n[11]);
        pos.needsUpdate = true;
      });
    });
    const base = D.layers[0];
    D.contacts.forEach((c) => {
      const f = new THREE.Vector3().fromArray(D.forces[c][k]), n = base.nodes[c][k];
      placeArrow(arrows[c], [n[3], n[7], n[11]], f, f.length() * D.force_scale);
    });
    document.getElementById("ocp-time").textContent =
      "t = " + D.t[k].toFixed(3) + " s   phase: " + D.phase[k];
    slider.value = k;
    viewer.set_dirty();
  }

  // Camera: orbit about the scene's centre; line and planar look at the x-z plane.  Three.js is
  // y-up and MeshCat turns the scene so that world z is up: world (x, y, z) is (x, z, -y) there.
  function placeCamera() {
    const c = D.center, d = D.view.map((v) => v * 1.25 * size);
    viewer.camera.position.set(c[0] + d[0], c[2] + d[2], -(c[1] + d[1]));
    viewer.controls.target.set(c[0], c[2], -c[1]);
    viewer.controls.update();
  }

  const slider = document.getElementById("ocp-slider");
  const playButton = document.getElementById("ocp-play");
  const speed = document.getElementById("ocp-speed");
  slider.max = S - 1;
  let playing = false, k = 0, simTime = D.t[0], last = null;
  slider.addEventListener("input", () => { k = parseInt(slider.value, 10); simTime = D.t[k]; show(k); });
  playButton.addEventListener("click", () => {
    playing = !playing;
    playButton.textContent = playing ? "pause" : "play";
    last = null;
  });
  function tick(now) {
    requestAnimationFrame(tick);
    if (!playing) return;
    if (last !== null) {
      simTime += (now - last) / 1000 * parseFloat(speed.value);
      if (simTime > D.t[S - 1]) simTime = D.t[0];
      let j = 0;
      while (j + 1 < S && D.t[j + 1] <= simTime) j++;
      if (j !== k) { k = j; show(k); }
    }
    last = now;
  }
  document.getElementById("ocp-title").textContent = D.name + " (" + D.space + ")" +
    (D.layers.length > 1 ? ": simulation solid, nominal as ghost" : ": nominal");
  document.getElementById("ocp-legend").textContent = D.force_scale > 0 ?
    "red arrows: contact forces on the object, 10 cm of arrow = " + (0.1 / D.force_scale).toPrecision(3) +
    " N (the largest, " + D.force_max.toPrecision(3) + " N, is drawn " +
    (D.force_max * D.force_scale).toPrecision(2) + " m long, 0.3 of the scene)" : "no contact force";
  // The floor, pedestals and labels; MeshCat's own 20 m grid hidden (ours lies under the bases).
  viewer.set_property(["Grid"], "visible", false);
  const floor = OcpParts.addFloor(THREE, viewer, D);
  const pedestals = OcpParts.addPedestals(THREE, viewer, D);
  const labels = OcpParts.addLabels(THREE, viewer, D, COLORS);
  placeCamera();
  // A simulation within a pixel of the nominal hides the ghost: say so.
  const notes = D.notes.slice();
  const pixel = 2 * 1.25 * size * Math.hypot.apply(null, D.view) *
    Math.tan(viewer.camera.fov * Math.PI / 360) / Math.max(window.innerHeight, 1);
  if (D.ghost_gap !== null && D.ghost_gap < pixel) {
    notes.push("the simulation follows the nominal to within a pixel; the ghost is hidden behind it " +
               "(largest gap " + D.ghost_gap.toPrecision(2) + " m)");
  }
  document.getElementById("ocp-notes").textContent = notes.join("; ");
  viewer.gui.open();  // the panel that toggles each part, open at start
  // "animation.html#sample=K" opens at sample K (links to a moment; screenshots).
  const m = /sample=(\d+)/.exec(window.location.hash);
  if (m) { k = Math.min(parseInt(m[1], 10), S - 1); simTime = D.t[k]; }
  show(k);
  requestAnimationFrame(tick);
  window.ocpViewer = { viewer: viewer, show: show, samples: S };
  // What was drawn, read back from the three.js objects (world z is three.js y): for a reader
  // of the page's DOM (the tests), not for the eye.
  const zOf = (o) => { o.updateMatrixWorld(true); return o.getWorldPosition(new THREE.Vector3()).y; };
  document.getElementById("meshcat-pane").dataset.drawn = JSON.stringify({
    floor: zOf(floor), labels: Object.keys(labels),
    pedestals: Object.fromEntries(Object.entries(pedestals).map(([a, m]) => [a, zOf(m)])),
    meshes: layers.map((p) => Object.values(p.arms).reduce((n, a) => n + (a.meshes ? a.meshes.length : 0), 0)),
    notes: notes });
})();
