// Parts of the 3-D scene beside the motion (see viewer.js, which this file precedes in the page):
// the floor, the arms' pedestals and name labels, and the arms' meshes.  World frame, z up, m.
// Objects set with viewer.set_object live in MeshCat's z-up tree; three.js itself is y-up, so a
// world height is an object's three.js world y (MeshCat turns its scene by -90 deg about x).
const OcpParts = (function () {
  "use strict";

  function decodeArray(b64, Type) {  // base64 of little-endian bytes -> a typed array
    const s = atob(b64), bytes = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) bytes[i] = s.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  function niceStep(x) {  // 1, 2 or 5 times a power of ten, at most x
    const p = Math.pow(10, Math.floor(Math.log10(x))), m = x / p;
    return p * (m >= 5 ? 5 : m >= 2 ? 2 : 1);
  }

  // The floor: a grid of 1-2-5 cells and a translucent plane at z = D.floor, under the whole scene.
  function addFloor(THREE, viewer, D) {
    const cell = niceStep(D.size / 8), half = cell * Math.ceil(0.9 * D.size / cell);
    const group = new THREE.Group();
    const grid = new THREE.GridHelper(2 * half, Math.round(2 * half / cell), 0x666666, 0x999999);
    grid.rotation.x = Math.PI / 2;  // its x-z plane onto the world x-y plane
    group.add(grid);
    const plane = new THREE.Mesh(new THREE.PlaneGeometry(2 * half, 2 * half),
      new THREE.MeshLambertMaterial({ color: 0xd8d8d0, transparent: true, opacity: 0.55,
                                      side: THREE.DoubleSide, depthWrite: false }));
    plane.position.z = -1e-4 * D.size;
    group.add(plane);
    group.position.set(Math.round(D.center[0] / cell) * cell, Math.round(D.center[1] / cell) * cell, D.floor);
    viewer.set_object(["ocp", "floor"], group);
    return group;
  }

  // A pedestal under each base that stands above the floor: a grey column down to the floor.
  function addPedestals(THREE, viewer, D) {
    const out = {};
    D.arms.forEach((arm) => {
      const b = D.bases[arm], h = b[11] - D.floor;
      if (!(h > 1e-6)) return;
      const r = 0.035 * D.size;
      const m = new THREE.Mesh(new THREE.CylinderGeometry(r, 1.15 * r, h, 24),
                               new THREE.MeshLambertMaterial({ color: 0x8a8a8a }));
      m.rotation.x = Math.PI / 2;  // the cylinder's y axis onto world z
      m.position.set(b[3], b[7], D.floor + 0.5 * h);
      viewer.set_object(["ocp", "pedestals", arm], m);
      out[arm] = m;
    });
    return out;
  }

  function textSprite(THREE, text, color, height) {
    const canvas = document.createElement("canvas"), ctx = canvas.getContext("2d");
    const px = 48;
    ctx.font = "bold " + px + "px sans-serif";
    canvas.width = Math.ceil(ctx.measureText(text).width) + 24;
    canvas.height = px + 20;
    ctx.font = "bold " + px + "px sans-serif";
    ctx.fillStyle = "rgba(255,255,255,0.8)";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#" + color.toString(16).padStart(6, "0");
    ctx.textBaseline = "middle";
    ctx.fillText(text, 12, canvas.height / 2);
    const sprite = new THREE.Sprite(new THREE.SpriteMaterial({
      map: new THREE.CanvasTexture(canvas), depthTest: false }));
    sprite.scale.set(height * canvas.width / canvas.height, height, 1);
    sprite.renderOrder = 20;
    return sprite;
  }

  // Each arm's name beside its base, out from the scene's centre, in the arm's colour.
  function addLabels(THREE, viewer, D, colors) {
    const out = {};
    D.arms.forEach((arm, ai) => {
      const b = D.bases[arm];
      let dx = b[3] - D.center[0], dy = b[7] - D.center[1];
      const n = Math.hypot(dx, dy);
      if (n > 1e-9) { dx /= n; dy /= n; } else { dx = 0; dy = -1; }
      const s = textSprite(THREE, arm, colors[ai % colors.length], 0.05 * D.size);
      s.position.set(b[3] + 0.12 * D.size * dx, b[7] + 0.12 * D.size * dy, b[11] + 0.04 * D.size);
      viewer.set_object(["ocp", "labels", arm], s);
      out[arm] = s;
    });
    return out;
  }

  // The embedded meshes as three.js geometries, once each (arms of one model share them).
  function meshGeometries(THREE, D) {
    return D.meshes.map((m) => {
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.BufferAttribute(decodeArray(m.vertices, Float32Array), 3));
      g.setIndex(new THREE.BufferAttribute(decodeArray(m.faces, Uint32Array), 1));
      g.computeVertexNormals();
      return g;
    });
  }

  // One layer's meshes of one arm: per mesh a three.js Mesh posed per sample by placeMeshes.
  function armMeshes(THREE, viewer, root, arm, geometries, indices, color, ghost) {
    const mat = new THREE.MeshPhongMaterial({
      color: color, flatShading: true, shininess: 15, side: THREE.DoubleSide,
      transparent: ghost, opacity: ghost ? 0.3 : 1.0, depthWrite: !ghost });
    const group = new THREE.Group(), meshes = indices.map((i) => {
      const m = new THREE.Mesh(geometries[i], mat);
      m.matrixAutoUpdate = false;
      group.add(m);
      return m;
    });
    viewer.set_object((root + "/" + arm + "/meshes").split("/"), group);
    return meshes;
  }

  function placeMeshes(meshes, poses, k) {  // poses: float32, per sample and mesh 12 floats
    const G = meshes.length;
    meshes.forEach((m, g) => {
      const o = (k * G + g) * 12, p = poses;
      m.matrix.set(p[o], p[o + 1], p[o + 2], p[o + 3], p[o + 4], p[o + 5], p[o + 6], p[o + 7],
                   p[o + 8], p[o + 9], p[o + 10], p[o + 11], 0, 0, 0, 1);
      m.matrixWorldNeedsUpdate = true;
    });
  }

  return { decodeArray: decodeArray, addFloor: addFloor, addPedestals: addPedestals,
           addLabels: addLabels, meshGeometries: meshGeometries, armMeshes: armMeshes,
           placeMeshes: placeMeshes };
})();
