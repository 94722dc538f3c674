// The longmotion web page: a three.js viewer around the WebAssembly package, which runs in a
// module Web Worker (worker.js). Scenes: generated rooms or dropped/opened GLB, glTF, OBJ, PLY.
// Request: clicks on the floor (start, end, via; drag for facing), a seat → sit, a bed → lie.
// Result: the skinned body from result.toGLB({ scene: false }) played by an AnimationMixer, gray
// sub-goal bodies, the route and the pelvis path on the floor, metrics, GLB / JSON downloads.
// Test hook: window.longmotionPage (state, ready, scene, request, lastResult, lastError, timings,
// floorToClient(x, z), pickAt(clientX, clientY)). URL parameters: ?room=SEED (default 7), ?autorun
// (synthesize the default request as soon as the room is ready), ?autoplay=0 (do not start playing).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { CoreClient, CancelledError } from './core-client.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const SHAPE_NAMES = ['stature', 'girth', 'leg length', 'shoulder width', 'hip width', 'torso length', 'arm length', 'head size', 'belly', 'limb thickness'];
const FPS = 30;
const DEG = 180 / Math.PI;

// ------------------------------------------------------------------ test hook / page state

const page = window.longmotionPage = {
  state: 'loading',      // loading | idle | busy (scene) | synthesizing
  ready: false,          // wasm + weights loaded and a scene shown
  scene: null,           // { name, objects, triangles, seats, beds, room, floorY }
  request: null,         // the request the Synthesize button sends (see buildRequest)
  lastResult: null,      // { frames, seconds, clipFrames, action, metrics, subgoals, drawn }
  lastError: null,       // text of the last error shown in the banner
  results: 0,            // count of motions shown
  errors: 0,             // count of errors shown
  cancelled: 0,          // count of cancelled syntheses
  scenes: 0,             // count of scenes shown
  timings: {},           // ms since navigation start, and seconds of each phase
  crossOriginIsolated: self.crossOriginIsolated === true,
  floorToClient: (x, z, y) => worldToClient(new THREE.Vector3(x, y ?? floorY, z)),
  playback: () => ({ playing, time: playTime, frame: currentFrame() }),
  affordances: () => ({ seats: sceneInfo?.seats ?? [], beds: sceneInfo?.beds ?? [] }),
  /** world position of a bone of the animated body (e.g. 'pelvis') at the current time, or null */
  bonePosition: (name) => {
    let b = null;
    motion?.root.traverse((o) => { if (!b && o.isBone && o.name === name) b = o; });
    if (!b) return null;
    motion.root.updateMatrixWorld(true);
    return b.getWorldPosition(new THREE.Vector3()).toArray();
  },
  /** the worker's pelvis joint (result.joints, joint 0) at a frame */
  pelvisAt: (f) => (motion ? Array.from(motion.pelvis.subarray(3 * f, 3 * f + 3)) : null),
};

// ------------------------------------------------------------------ three.js set-up

const view = $('view');
let renderer;
try {
  renderer = new THREE.WebGLRenderer({ antialias: true });
} catch (e) {
  $('error-text').textContent = `this browser cannot show the 3D view (WebGL is not available): ${e.message}`;
  $('error').hidden = false;
  $('status').textContent = 'Not ready: no WebGL.';
  throw e;
}
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
renderer.outputColorSpace = THREE.SRGBColorSpace;
view.prepend(renderer.domElement);

const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0xeef0f3);
const camera = new THREE.PerspectiveCamera(45, 1, 0.02, 500);
camera.position.set(4, 6, 10);
const controls = new OrbitControls(camera, renderer.domElement);
controls.enableDamping = false;
controls.maxPolarAngle = Math.PI * 0.495;

scene3.add(new THREE.HemisphereLight(0xffffff, 0x8a8070, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(3, 8, 5);
scene3.add(sun);
const fill = new THREE.DirectionalLight(0xffffff, 0.5);
fill.position.set(-4, 3, -6);
scene3.add(fill);

const sceneGroup = new THREE.Group();   // scene meshes, grid, seat marks
const requestGroup = new THREE.Group(); // start / end / via markers
const resultGroup = new THREE.Group();  // body, sub-goal bodies, paths
scene3.add(sceneGroup, requestGroup, resultGroup);

let dirty = true;
const requestRender = () => { dirty = true; };
controls.addEventListener('change', requestRender);

function resize() {
  const w = view.clientWidth || 1, h = view.clientHeight || 1;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  requestRender();
}
new ResizeObserver(resize).observe(view);
resize();

function worldToClient(v) {
  const p = v.clone().project(camera);
  const r = renderer.domElement.getBoundingClientRect();
  return { x: r.left + (p.x + 1) / 2 * r.width, y: r.top + (1 - p.y) / 2 * r.height, visible: Math.abs(p.x) <= 1 && Math.abs(p.y) <= 1 && p.z < 1 };
}

function disposeTree(obj) {
  obj.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    if (o.material) (Array.isArray(o.material) ? o.material : [o.material]).forEach((m) => m.dispose());
  });
}
function clearGroup(g) {
  for (const c of [...g.children]) { g.remove(c); disposeTree(c); }
}

// ------------------------------------------------------------------ UI helpers

function setStatus(text) { $('status').textContent = text; }
function showError(e) {
  const text = typeof e === 'string' ? e : (e && e.message) || String(e);
  page.lastError = text;
  page.errors += 1;
  $('error-text').textContent = text;
  $('error').hidden = false;
  console.warn('longmotion:', text);
}
function clearError() { $('error').hidden = true; }
$('error-close').onclick = clearError;

function setState(s) {
  page.state = s;
  const busy = s !== 'idle';
  $('btn-synth').disabled = busy || !sceneInfo;
  $('btn-room').disabled = busy;
  $('file-input').disabled = busy;
  $('btn-cancel').disabled = s !== 'synthesizing';
  $('btn-glb').disabled = busy || !motion;
  $('btn-json').disabled = busy || !motion;
}

const fmt = (v, d = 2) => (typeof v === 'number' ? v.toFixed(d) : String(v));

// ------------------------------------------------------------------ the worker

const core = new CoreClient(new URL('./worker.js', import.meta.url), window.__longmotionWorker);
let crashes = 0;
core.onCrash = (msg) => {
  crashes += 1;
  if (!page.ready || crashes > 3) { showError(`the synthesis worker stopped: ${msg}`); return; }
  showError(`the synthesis worker stopped (${msg}); restarting it`);
  restartCore();
};

// ------------------------------------------------------------------ scene

let sceneInfo = null;
let sceneSource = null; // { kind: 'room', seed } | { kind: 'file', bytes, name, format, up, scale }
let floorY = 0;
let pickMeshes = [];    // meshes the pointer can hit (furniture, floor, seat / bed marks)

const CATEGORY_COLORS = {
  floor: 0xcfc8ba, wall: 0xe2ddd4, sofa: 0x5f86b3, chair: 0xb07a4a, armchair: 0x7d6aa8, stool: 0xc2985c,
  bench: 0x9a7a5c, table: 0x8d6b4d, coffee_table: 0x94714f, desk: 0x8a6d55, bed: 0x7ea86a, cabinet: 0xa29c8e,
  shelf: 0xa08c70, tv: 0x3a3d42, lamp: 0xd9c27a,
};
function categoryColor(cat, index) {
  if (CATEGORY_COLORS[cat] !== undefined) return new THREE.Color(CATEGORY_COLORS[cat]);
  return new THREE.Color().setHSL(((index * 0.618034) % 1), 0.35, 0.55);
}

function showScene(reply) {
  clearGroup(sceneGroup);
  clearResult();
  const info = reply.info;
  const { positions, indices, faceObject } = reply.mesh;
  sceneInfo = info;
  const objects = info.objects;
  const floorObj = objects.find((o) => o.category === 'floor');
  floorY = floorObj ? floorObj.boundsMax[1] : (info.boundsMin[1] <= 0 && info.boundsMax[1] >= 0 ? 0 : info.boundsMin[1]);

  // split into opaque furniture/floor and see-through walls; non-indexed so faces get flat colours
  const colors = objects.map((o, i) => categoryColor(o.category, i));
  const unknown = new THREE.Color(0xb0aaa0);
  const nTri = indices.length / 3;
  const isWall = (o) => o >= 0 && o < objects.length && (objects[o].category === 'wall' || objects[o].category === 'ceiling');
  let nWall = 0;
  for (let t = 0; t < nTri; ++t) if (isWall(faceObject[t])) ++nWall;
  const part = (n) => ({ pos: new Float32Array(9 * n), col: new Float32Array(9 * n), obj: new Int32Array(n), n: 0 });
  const parts = { solid: part(nTri - nWall), wall: part(nWall) };
  for (let t = 0; t < nTri; ++t) {
    const o = faceObject[t];
    const p = isWall(o) ? parts.wall : parts.solid;
    const c = o >= 0 && o < colors.length ? colors[o] : unknown;
    for (let k = 0; k < 3; ++k) {
      const v = indices[3 * t + k], at = 9 * p.n + 3 * k;
      p.pos[at] = positions[3 * v]; p.pos[at + 1] = positions[3 * v + 1]; p.pos[at + 2] = positions[3 * v + 2];
      p.col[at] = c.r; p.col[at + 1] = c.g; p.col[at + 2] = c.b;
    }
    p.obj[p.n++] = o;
  }
  pickMeshes = [];
  for (const [key, part] of Object.entries(parts)) {
    if (!part.n) continue;
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(part.pos, 3));
    g.setAttribute('color', new THREE.BufferAttribute(part.col, 3));
    g.computeVertexNormals();
    const m = key === 'wall'
      ? new THREE.MeshStandardMaterial({ color: 0xe6e1d8, transparent: true, opacity: 0.22, depthWrite: false, side: THREE.DoubleSide })
      : new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.9, metalness: 0, side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 });
    const mesh = new THREE.Mesh(g, m);
    mesh.name = key;
    mesh.userData.faceObject = part.obj;
    mesh.renderOrder = key === 'wall' ? 2 : 0;
    sceneGroup.add(mesh);
    if (key === 'solid') pickMeshes.push(mesh);
  }

  // floor grid (0.5 m) over the bounds
  const min = info.boundsMin, max = info.boundsMax;
  const cx = (min[0] + max[0]) / 2, cz = (min[2] + max[2]) / 2;
  const size = Math.max(2, Math.ceil(Math.max(max[0] - min[0], max[2] - min[2]) + 2));
  const grid = new THREE.GridHelper(size, size * 2, 0x8f959e, 0xc3c7cc);
  grid.position.set(Math.round(cx * 2) / 2, floorY + 0.003, Math.round(cz * 2) / 2);
  grid.material.transparent = true;
  grid.material.opacity = 0.55;
  sceneGroup.add(grid);
  // an invisible floor plane so clicks outside the scene's own floor still hit y = floorY
  const floorPlane = new THREE.Mesh(new THREE.PlaneGeometry(size * 3, size * 3).rotateX(-Math.PI / 2),
    new THREE.MeshBasicMaterial({ visible: false }));
  floorPlane.position.set(cx, floorY, cz);
  floorPlane.userData.kind = 'floor';
  sceneGroup.add(floorPlane);
  pickMeshes.push(floorPlane);

  // seat and bed marks (click targets)
  const mark = (af, i, kind) => {
    const geo = new THREE.PlaneGeometry(2 * af.halfWidth, 2 * af.halfDepth).rotateX(-Math.PI / 2);
    const mat = new THREE.MeshBasicMaterial({ color: kind === 'seat' ? 0xe86a8a : 0x4a90d9, transparent: true, opacity: 0.45, depthWrite: false, side: THREE.DoubleSide });
    const m = new THREE.Mesh(geo, mat);
    m.position.set(af.center[0], af.center[1] + 0.012, af.center[2]);
    m.rotation.y = af.headingDeg / DEG;
    m.userData = { kind, index: i, affordance: af };
    m.renderOrder = 1;
    sceneGroup.add(m);
    pickMeshes.unshift(m);
  };
  info.seats.forEach((s, i) => mark(s, i, 'seat'));
  info.beds.forEach((b, i) => mark(b, i, 'bed'));

  frameCamera(info);
  const counts = `${info.objects.length} objects, ${info.triangles} triangles, ${info.seats.length} seats, ${info.beds.length} beds`;
  $('scene-info').textContent = `${reply.name}: ${counts}`;
  page.scene = { name: reply.name, objects: info.objects.length, triangles: info.triangles, seats: info.seats.length, beds: info.beds.length,
                 room: info.room ?? null, floorY, boundsMin: info.boundsMin, boundsMax: info.boundsMax };
  page.scenes += 1;
  requestRender();
}

function frameCamera(info) {
  const min = new THREE.Vector3(...info.boundsMin), max = new THREE.Vector3(...info.boundsMax);
  const center = min.clone().add(max).multiplyScalar(0.5);
  center.y = floorY;
  const radius = Math.max(1, 0.5 * Math.hypot(max.x - min.x, max.z - min.z));
  const dir = new THREE.Vector3(0.25, 1.25, 0.95).normalize();
  const dist = radius / Math.sin((camera.fov / 2) / DEG) * 0.95;
  camera.position.copy(center).addScaledVector(dir, dist);
  camera.near = Math.max(0.01, dist / 200);
  camera.far = dist * 20;
  camera.updateProjectionMatrix();
  controls.target.copy(center);
  controls.update();
}

async function loadRoom(seed) {
  if (!Number.isInteger(seed) || seed < 0) { showError(`room seed: expected an integer ≥ 0, got ${$('room-seed').value}`); return false; }
  clearError();
  setState('busy');
  setStatus(`Generating room ${seed}…`);
  const t0 = performance.now();
  try {
    const reply = await core.call('room', { seed });
    showScene(reply);
    sceneSource = { kind: 'room', seed };
    page.timings.room = { ms: performance.now() - t0, coreSeconds: reply.seconds, at: performance.now() };
    defaultRequestFor(reply.info);
    setStatus(`Room ${seed} ready (${reply.seconds.toFixed(2)} s). Press Synthesize, or click the floor to change the request.`);
    return true;
  } catch (e) {
    if (!(e instanceof CancelledError)) showError(e);
    setStatus('Room generation failed.');
    return false;
  } finally {
    setState('idle');
  }
}

const FORMATS = { glb: 'glb', gltf: 'gltf', obj: 'obj', ply: 'ply' };
async function loadFile(file) {
  clearError();
  const ext = (file.name.match(/\.([^.]+)$/) || [])[1]?.toLowerCase();
  if (!FORMATS[ext]) { showError(`${file.name}: not a scene file (open a .glb, .gltf, .obj or .ply)`); return false; }
  const bytes = new Uint8Array(await file.arrayBuffer());
  return loadBytes({ bytes, name: file.name, format: FORMATS[ext] });
}

async function loadBytes(src) {
  const up = $('up-axis').value;
  const scale = Number($('scale').value);
  if (!(scale >= 1e-4 && scale <= 1e4)) { showError(`scale: expected a number in [0.0001, 10000], got ${$('scale').value}`); return false; }
  setState('busy');
  setStatus(`Loading ${src.name} (${(src.bytes.length / 1024).toFixed(0)} KB)…`);
  try {
    const copy = src.bytes.slice(); // keep ours for reloads (up / scale changes, worker restarts)
    const reply = await core.call('load', { bytes: copy.buffer, name: src.name, format: src.format, up, scale }, [copy.buffer]);
    showScene(reply);
    sceneSource = { kind: 'file', ...src, up, scale };
    resetRequest();
    const s = reply.info.seats.length ? ' Click a seat to sit there.' : '';
    setStatus(`${src.name} loaded (${reply.seconds.toFixed(2)} s). Click the floor for the start, then the end.${s}`);
    return true;
  } catch (e) {
    if (!(e instanceof CancelledError)) showError(e);
    setStatus(sceneInfo ? 'Could not load the file; the previous scene is still there.' : 'Could not load the file.');
    return false;
  } finally {
    setState('idle');
  }
}

async function reloadSource() {
  if (!sceneSource) return;
  if (sceneSource.kind === 'room') {
    const keep = { start, end, via: [...via], action: $('action').value };
    await loadRoom(sceneSource.seed);
    ({ start, end } = keep); via = keep.via; $('action').value = keep.action; // keep the user's request
    updateRequest();
  } else {
    await loadBytes(sceneSource);
  }
}

// ------------------------------------------------------------------ request

let start = null; // { x, z, heading? }
let end = null;   // { x, z, heading?, seat?, bed? }
let via = [];     // [{ x, z }]
let mode = 'start';

function defaultRequestFor(info) {
  // as `longmotion demo`: from the door (the first target) to the sofa (else any seat), sit
  resetRequest();
  const room = info.room;
  if (!room) return;
  start = { x: room.targets[0][0], z: room.targets[0][1] };
  let seat = -1;
  info.seats.forEach((s, i) => { if (seat < 0 || info.objects[s.object]?.category === 'sofa') seat = i; });
  if (seat >= 0) setEndSeat(seat, 'seat');
  else if (room.targets.length > 1) { const t = room.targets.at(-1); end = { x: t[0], z: t[1] }; $('action').value = 'walk'; }
  setMode('orbit');
  updateRequest();
}

function resetRequest() {
  start = null; end = null; via = [];
  $('action').value = 'walk';
  setMode('start');
  updateRequest();
}

function setEndSeat(i, kind) {
  const af = kind === 'seat' ? sceneInfo.seats[i] : sceneInfo.beds[i];
  end = { x: af.center[0], z: af.center[2], [kind]: i };
  $('action').value = kind === 'seat' ? 'sit' : 'lie';
}

function setMode(m) {
  mode = m;
  for (const b of document.querySelectorAll('.modes button')) b.setAttribute('aria-pressed', String(b.dataset.mode === m));
  renderer.domElement.style.cursor = m === 'orbit' ? 'grab' : 'crosshair';
}
for (const b of document.querySelectorAll('.modes button')) b.onclick = () => setMode(b.dataset.mode);

const pointText = (p) => (p ? `(${p.x.toFixed(2)}, ${p.z.toFixed(2)})${p.heading !== undefined ? ` facing ${p.heading.toFixed(0)}°` : ''}` : '—');

function buildRequest() {
  const steps = $('steps').value.trim();
  if (!start || (!end && !steps)) return null;
  const beta = betaValues();
  const r = {
    start: start.heading !== undefined ? [start.x, start.z, start.heading] : [start.x, start.z],
    seed: Number($('seed').value),
    candidates: Number($('candidates').value),
    optimize: $('optimize').checked,
    locomotion: $('locomotion').value,
  };
  if (steps) r.steps = steps; // a script (the CLI's --steps grammar) instead of end / action
  else {
    r.end = end.heading !== undefined && $('action').value === 'walk' ? [end.x, end.z, end.heading] : [end.x, end.z];
    r.action = $('action').value;
  }
  if (via.length) r.via = via.map((p) => [p.x, p.z]);
  if (beta.some((b) => b !== 0)) r.beta = beta;
  return r;
}

function updateRequest() {
  $('start-text').textContent = pointText(start);
  let et = pointText(end);
  if (end?.seat !== undefined) et += ` — seat ${end.seat + 1} (${sceneInfo.objects[sceneInfo.seats[end.seat].object]?.name ?? '?'})`;
  if (end?.bed !== undefined) et += ` — bed ${end.bed + 1}`;
  $('end-text').textContent = et;
  $('via-text').textContent = via.length ? via.map(pointText).join(' → ') : 'none';
  page.request = buildRequest();
  drawMarkers();
}
$('steps').addEventListener('input', () => updateRequest());
for (const id of ['action', 'seed', 'candidates', 'optimize', 'locomotion']) $(id).addEventListener('change', () => {
  if (id === 'action' && $('action').value !== 'sit' && end) delete end.seat;
  if (id === 'action' && $('action').value !== 'lie' && end) delete end.bed;
  updateRequest();
});
$('btn-clear-via').onclick = () => { via = []; updateRequest(); };

function markerDisc(color, radius) {
  const g = new THREE.CylinderGeometry(radius, radius, 0.02, 28);
  return new THREE.Mesh(g, new THREE.MeshStandardMaterial({ color, roughness: 0.6 }));
}
function drawMarkers() {
  clearGroup(requestGroup);
  const put = (p, color, r) => {
    const m = markerDisc(color, r);
    const af = p.seat !== undefined ? sceneInfo.seats[p.seat] : p.bed !== undefined ? sceneInfo.beds[p.bed] : null;
    m.position.set(p.x, (af ? af.center[1] : floorY) + 0.012, p.z); // on the seat / bed top
    requestGroup.add(m);
    if (p.heading !== undefined) {
      const d = new THREE.Vector3(Math.sin(p.heading / DEG), 0, Math.cos(p.heading / DEG));
      const a = new THREE.ArrowHelper(d, new THREE.Vector3(p.x, floorY + 0.03, p.z), 0.45, color, 0.14, 0.09);
      requestGroup.add(a);
    }
  };
  if (start) put(start, 0x2e9e48, 0.12);
  if (end) put(end, 0xd23c3c, 0.12);
  via.forEach((p) => put(p, 0xe3b21b, 0.07));
  requestRender();
}

// ------------------------------------------------------------------ pointer: picking on the floor

const raycaster = new THREE.Raycaster();
function pickAt(clientX, clientY) {
  if (!sceneInfo) return null;
  const r = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const hits = raycaster.intersectObjects(pickMeshes, false);
  const plane = new THREE.Plane(new THREE.Vector3(0, 1, 0), -floorY);
  const onFloor = raycaster.ray.intersectPlane(plane, new THREE.Vector3());
  if (!hits.length && !onFloor) return null;
  const h = hits[0];
  const res = { floor: onFloor ? { x: onFloor.x, z: onFloor.z } : { x: h.point.x, z: h.point.z } };
  if (h) {
    if (h.object.userData.kind === 'seat' || h.object.userData.kind === 'bed') res[h.object.userData.kind] = h.object.userData.index;
    else if (h.object.userData.faceObject) {
      const o = h.object.userData.faceObject[h.faceIndex];
      const nearest = (list) => {
        let best = -1, bd = Infinity;
        list.forEach((a, i) => { if (a.object === o) { const d = Math.hypot(a.center[0] - h.point.x, a.center[2] - h.point.z); if (d < bd) { bd = d; best = i; } } });
        return best;
      };
      const s = nearest(sceneInfo.seats), b = nearest(sceneInfo.beds);
      if (s >= 0) res.seat = s; else if (b >= 0) res.bed = b;
      res.object = o;
      res.category = sceneInfo.objects[o]?.category ?? null;
    }
  }
  return res;
}
page.pickAt = pickAt;

let drag = null;
const container = view;
container.addEventListener('pointerdown', (e) => {
  if (e.button !== 0 || e.target !== renderer.domElement) return;
  const m = e.shiftKey ? 'via' : mode;
  if (m === 'orbit' || page.state === 'busy' || page.state === 'loading') return;
  const hit = pickAt(e.clientX, e.clientY);
  if (!hit) return;
  e.stopPropagation(); // the pick takes this gesture; OrbitControls (on the canvas) does not see it
  e.preventDefault();
  clearError();
  if (m === 'via') {
    if (via.length >= 64) { showError('at most 64 via points'); return; }
    via.push(hit.floor);
    updateRequest();
    return;
  }
  if (m === 'end' && (hit.seat !== undefined || hit.bed !== undefined)) {
    setEndSeat(hit.seat ?? hit.bed, hit.seat !== undefined ? 'seat' : 'bed');
    updateRequest();
    setMode('orbit');
    return;
  }
  const p = { x: hit.floor.x, z: hit.floor.z };
  if (m === 'start') start = p;
  else { end = p; $('action').value = 'walk'; }
  drag = { mode: m, p, pointerId: e.pointerId };
  container.setPointerCapture(e.pointerId);
  updateRequest();
}, { capture: true });
container.addEventListener('pointermove', (e) => {
  if (!drag || e.pointerId !== drag.pointerId) return;
  const hit = pickAt(e.clientX, e.clientY);
  if (!hit) return;
  const dx = hit.floor.x - drag.p.x, dz = hit.floor.z - drag.p.z;
  if (Math.hypot(dx, dz) > 0.15) drag.p.heading = Math.round(Math.atan2(dx, dz) * DEG * 10) / 10;
  else delete drag.p.heading;
  updateRequest();
}, { capture: true });
const endDrag = (e) => {
  if (!drag || e.pointerId !== drag.pointerId) return;
  const m = drag.mode;
  drag = null;
  if (container.hasPointerCapture(e.pointerId)) container.releasePointerCapture(e.pointerId);
  if (m === 'start') setMode('end');
  else if (m === 'end') setMode('orbit');
  e.stopPropagation();
};
container.addEventListener('pointerup', endDrag, { capture: true });
container.addEventListener('pointercancel', endDrag, { capture: true });

// ------------------------------------------------------------------ body shape

const betaMore = $('beta-more');
for (let i = 1; i < 10; ++i) {
  const row = document.createElement('div');
  row.className = 'row';
  row.innerHTML = `<label for="beta-${i}">${SHAPE_NAMES[i]}</label><input id="beta-${i}" class="beta" data-index="${i}" type="range" min="-3" max="3" step="0.1" value="0"><span class="value" id="beta-${i}-value">0.0</span>`;
  betaMore.append(row);
}
const betaValues = () => Array.from({ length: 10 }, (_, i) => Number($(`beta-${i}`).value));
let statureTimer = 0;
function updateStature() {
  for (let i = 1; i < 10; ++i) $(`beta-${i}-value`).textContent = Number($(`beta-${i}`).value).toFixed(1);
  clearTimeout(statureTimer);
  statureTimer = setTimeout(async () => {
    try {
      const { stature } = await core.call('stature', { beta: betaValues() });
      $('stature-label').textContent = `${stature.toFixed(2)} m`;
      page.stature = stature;
    } catch { /* the worker restarts: keep the old label */ }
  }, 120);
  updateRequest();
}
for (const el of document.querySelectorAll('input.beta')) el.addEventListener('input', updateStature);
$('btn-reset-shape').onclick = () => { for (const el of document.querySelectorAll('input.beta')) el.value = 0; updateStature(); };

// ------------------------------------------------------------------ synthesis

let cancelFlag = null;
let cancelTimer = 0;

async function synthesize() {
  if (page.state !== 'idle') return;
  clearError();
  const request = buildRequest();
  if (!request) { showError('set the start and the end first: click on the floor (Start, then End)'); return; }
  pause();
  setState('synthesizing');
  $('progress-box').hidden = false;
  $('progress').value = 0;
  $('progress-label').textContent = 'starting…';
  setStatus('Synthesizing in the worker… (the page stays usable; Cancel stops it)');
  cancelFlag = page.crossOriginIsolated ? new Int32Array(new SharedArrayBuffer(4)) : null;
  const t0 = performance.now();
  page.timings.synthStart = t0;
  try {
    const r = await core.call('synthesize', { request, cancel: cancelFlag }, [], (stage, fraction) => {
      $('progress').value = fraction;
      $('progress-label').textContent = `${stage} ${Math.round(fraction * 100)} %`;
    });
    page.timings.synth = { ms: performance.now() - t0, coreSeconds: r.seconds, exportSeconds: r.exportSeconds };
    $('progress-label').textContent = 'loading the motion…';
    await showResult(r, request);
  } catch (e) {
    if (e instanceof CancelledError || /cancelled/.test(e.message)) {
      page.cancelled += 1;
      setStatus('Cancelled.');
    } else {
      showError(e);
      setStatus('Synthesis failed (see the message above); change the request and try again.');
    }
  } finally {
    clearTimeout(cancelTimer);
    cancelFlag = null;
    $('progress-box').hidden = true;
    if (page.state === 'synthesizing') setState('idle');
  }
}
$('btn-synth').onclick = synthesize;

$('btn-cancel').onclick = () => {
  if (page.state !== 'synthesizing') return;
  $('progress-label').textContent = 'cancelling…';
  if (cancelFlag) {
    Atomics.store(cancelFlag, 0, 1); // onProgress returns false at the next report
    cancelTimer = setTimeout(() => restartCore('Cancelled (the worker was restarted).'), 4000); // a stage that reports nothing for long
  } else {
    restartCore('Cancelled (the worker was restarted).');
  }
};

// Terminates the worker and starts a fresh one, then shows the same scene again.
async function restartCore(doneText) {
  core.restart();
  setState('busy');
  setStatus('Restarting the worker…');
  try {
    await core.call('init');
    setState('idle');
    await reloadSource();
    if (doneText) setStatus(doneText);
  } catch (e) {
    showError(e);
  } finally {
    if (page.state === 'busy') setState('idle');
  }
}

// ------------------------------------------------------------------ result: body, paths, metrics, playback

const loader = new GLTFLoader();
let motion = null; // { mixer, duration, frames, root, subgoals: [], paths: [] }
let playing = false;
let playTime = 0;
let firstFramePending = null;

function clearResult() {
  if (motion) { motion.mixer.stopAllAction(); motion.mixer.uncacheRoot(motion.root); }
  clearGroup(resultGroup);
  motion = null;
  playing = false;
  $('btn-play').disabled = true;
  $('btn-play').textContent = 'Play';
  $('scrub').disabled = true;
  $('frame-label').textContent = '—';
  $('btn-glb').disabled = true;
  $('btn-json').disabled = true;
  $('metrics').innerHTML = '<tbody><tr><td>No motion yet.</td></tr></tbody>';
  page.lastResult = null;
}

function floorLine(points, color, y, dashed) {
  const g = new THREE.BufferGeometry().setFromPoints(points.map(([x, z]) => new THREE.Vector3(x, y, z)));
  const m = dashed ? new THREE.LineDashedMaterial({ color, dashSize: 0.12, gapSize: 0.08 }) : new THREE.LineBasicMaterial({ color });
  const l = new THREE.Line(g, m);
  if (dashed) l.computeLineDistances();
  return l;
}

async function showResult(r, request) {
  const t0 = performance.now();
  const gltf = await loader.parseAsync(r.glb.buffer.slice(r.glb.byteOffset, r.glb.byteOffset + r.glb.byteLength), '');
  clearResult();
  const root = gltf.scene;
  const subgoals = [];
  root.traverse((o) => {
    if (o.isSkinnedMesh) o.frustumCulled = false;
    else if (o.isMesh && /^subgoal/.test(o.name)) {
      subgoals.push(o);
      o.material.transparent = true;
      o.material.opacity = 0.55;
      o.material.depthWrite = false;
      o.renderOrder = 3;
    }
  });
  resultGroup.add(root);
  const clip = gltf.animations[0];
  const mixer = new THREE.AnimationMixer(root);
  if (clip) mixer.clipAction(clip).play();
  const paths = [];
  const route = [];
  for (let i = 0; i + 1 < r.path.length; i += 2) route.push([r.path[i], r.path[i + 1]]);
  if (route.length > 1) paths.push(floorLine(route, 0x2f6fb3, floorY + 0.018, true));
  const pel = [];
  for (let f = 0; f < r.frames; ++f) pel.push([r.pelvis[3 * f], r.pelvis[3 * f + 2]]);
  if (pel.length > 1) paths.push(floorLine(pel, 0xe07a1f, floorY + 0.024, false));
  for (const p of paths) resultGroup.add(p);
  motion = { mixer, duration: clip ? clip.duration : (r.frames - 1) / FPS, frames: r.frames, root, subgoals, paths, fps: r.fps || FPS, pelvis: r.pelvis };
  applyToggles();
  $('scrub').max = String(r.frames - 1);
  $('scrub').disabled = false;
  $('btn-play').disabled = false;
  showMetrics(r.metrics, r);
  page.lastResult = {
    frames: r.frames, fps: r.fps, clipFrames: clip ? Math.round(clip.duration * FPS) + 1 : 0, seconds: r.metrics.seconds,
    action: r.metrics.action, metrics: r.metrics, subgoals: r.subgoals.length, sit: r.sit, request, drawn: false,
    subgoalBodies: subgoals.length, pathPoints: route.length, glbBytes: r.glb.byteLength,
  };
  page.results += 1;
  page.timings.glbLoad = { ms: performance.now() - t0 };
  seek(0);
  if (params.get('autoplay') !== '0') play();
  firstFramePending = performance.now();
  setStatus(`Motion: ${r.frames} frames (${r.metrics.seconds.toFixed(1)} s), ${r.metrics.steps ? `a script of ${r.metrics.steps.length} steps` : r.metrics.action}; synthesized in ${r.seconds.toFixed(2)} s.`);
  setState('idle');
}

const METRIC_ROWS = [
  ['frames', 'frames', 0], ['seconds', 'seconds', 2], ['segments', 'segments', 0], ['route_length_m', 'route length (m)', 2],
  ['non_collision', 'non-collision', 4], ['contact', 'contact', 3], ['foot_skate_mps', 'foot skate (m/s)', 3],
  ['goal_err_m', 'goal error (m)', 3], ['sit_success', 'sit success', null], ['penetration_mean', 'penetration mean', 4],
];
function showMetrics(m, r) {
  const rows = [];
  for (const [k, label, d] of METRIC_ROWS) if (m[k] !== undefined) rows.push([label, d === null ? (m[k] ? 'yes' : 'no') : fmt(m[k], d)]);
  const t = m.timings_s || {};
  rows.push(['time: plan / sub-goals', `${fmt(t.plan)} / ${fmt(t.subgoals)} s`]);
  rows.push(['time: segments / optimize', `${fmt(t.segments)} / ${fmt(t.optimize)} s`]);
  rows.push(['time: synthesis (worker)', `${fmt(r.seconds)} s`]);
  for (const [i, s] of (m.steps || []).entries())
    rows.push([`step ${i + 1}: ${s.kind}`, `${s.success ? 'ok' : 'failed'}, frames ${s.frames[0]}–${s.frames[1]}`]);
  const tb = document.createElement('tbody');
  for (const [a, b] of rows) {
    const tr = tb.insertRow();
    tr.insertCell().textContent = a;
    tr.insertCell().textContent = b;
  }
  $('metrics').replaceChildren(tb);
}

function applyToggles() {
  if (!motion) return;
  for (const s of motion.subgoals) s.visible = $('show-subgoals').checked;
  for (const p of motion.paths) p.visible = $('show-path').checked;
  requestRender();
}
$('show-subgoals').onchange = applyToggles;
$('show-path').onchange = applyToggles;

const currentFrame = () => (motion ? Math.min(motion.frames - 1, Math.round(playTime * motion.fps)) : 0);
function seek(t) {
  if (!motion) return;
  playTime = Math.max(0, Math.min(motion.duration, t));
  // the clip loops (LoopRepeat), so its time must stay below the duration to show the last frame
  motion.mixer.setTime(Math.min(playTime, Math.max(0, motion.duration - 1e-5)));
  const f = currentFrame();
  $('scrub').value = String(f);
  $('frame-label').textContent = `${f + 1}/${motion.frames} · ${playTime.toFixed(2)} s`;
  requestRender();
}
function play() {
  if (!motion) return;
  if (playTime >= motion.duration) seek(0);
  playing = true;
  $('btn-play').textContent = 'Pause';
}
function pause() {
  playing = false;
  $('btn-play').textContent = 'Play';
}
$('btn-play').onclick = () => (playing ? pause() : play());
$('scrub').addEventListener('input', () => { pause(); seek(Number($('scrub').value) / (motion?.fps || FPS)); });

// downloads
function save(bytes, name, type) {
  const url = URL.createObjectURL(new Blob([bytes], { type }));
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 5000);
}
$('btn-glb').onclick = async () => {
  try { const { bytes } = await core.call('glb'); save(bytes, 'motion.glb', 'model/gltf-binary'); } catch (e) { showError(e); }
};
$('btn-json').onclick = async () => {
  try { const { text } = await core.call('json'); save(text, 'motion.json', 'application/json'); } catch (e) { showError(e); }
};

// ------------------------------------------------------------------ scene inputs

$('btn-room').onclick = () => loadRoom(Number($('room-seed').value));
$('room-seed').addEventListener('keydown', (e) => { if (e.key === 'Enter') loadRoom(Number($('room-seed').value)); });
$('file-input').addEventListener('change', async () => {
  const f = $('file-input').files[0];
  if (f) await loadFile(f);
  $('file-input').value = '';
});
// a changed up axis or scale reloads an opened file
for (const id of ['up-axis', 'scale']) $(id).addEventListener('change', () => {
  const s = sceneSource;
  if (s?.kind === 'file' && page.state === 'idle' && (s.up !== $('up-axis').value || s.scale !== Number($('scale').value))) loadBytes(s);
});

let dragDepth = 0;
document.addEventListener('dragenter', (e) => { if (e.dataTransfer?.types?.includes('Files')) { dragDepth += 1; $('drop-overlay').hidden = false; } });
document.addEventListener('dragleave', () => { dragDepth = Math.max(0, dragDepth - 1); if (!dragDepth) $('drop-overlay').hidden = true; });
document.addEventListener('dragover', (e) => e.preventDefault());
document.addEventListener('drop', async (e) => {
  e.preventDefault();
  dragDepth = 0;
  $('drop-overlay').hidden = true;
  const f = e.dataTransfer?.files?.[0];
  if (!f) return;
  if (page.state !== 'idle') { showError('busy: wait for the current job (or cancel it) before dropping a file'); return; }
  await loadFile(f);
});

// ------------------------------------------------------------------ render loop

let lastNow = performance.now();
function frame(now) {
  requestAnimationFrame(frame);
  const dt = Math.min(0.1, (now - lastNow) / 1000);
  lastNow = now;
  if (playing && motion) {
    let t = playTime + dt * Number($('speed').value);
    if (t > motion.duration + 1) t = 0; // hold the last frame for a second, then loop
    seek(t);
  }
  if (!dirty) return;
  dirty = false;
  renderer.render(scene3, camera);
  if (firstFramePending !== null && page.lastResult) {
    page.lastResult.drawn = true;
    page.timings.firstFrame = { at: performance.now(), ms: performance.now() - firstFramePending };
    firstFramePending = null;
  }
}
requestAnimationFrame(frame);

// ------------------------------------------------------------------ start-up

window.addEventListener('keydown', (e) => {
  if (e.target instanceof Element && e.target.closest('input, select, textarea, button, summary, a')) return; // their own keys
  if (e.key === ' ' && motion) { e.preventDefault(); playing ? pause() : play(); }
  if (e.key === 'Escape' && page.state === 'synthesizing') $('btn-cancel').click();
});

(async () => {
  setStatus('Loading the WebAssembly module and the weights…');
  const seedParam = params.get('room');
  if (seedParam !== null) $('room-seed').value = seedParam;
  try {
    const t0 = performance.now();
    const init = await core.call('init');
    page.timings.wasm = { at: performance.now(), ms: performance.now() - t0, coreSeconds: init.seconds };
    page.body = init.body;
    $('stature-label').textContent = `${init.body.stature_m.toFixed(2)} m`;
    page.stature = init.body.stature_m;
  } catch (e) {
    showError(`could not load the WebAssembly module or the weights: ${e.message}`);
    setStatus('Not ready: the WebAssembly module or the weights did not load (is the server running from the repository, and was the wasm built?).');
    return;
  }
  setState('idle');
  await loadRoom(Number($('room-seed').value));
  page.ready = true;
  page.timings.ready = performance.now();
  if (params.has('autorun') && page.request) await synthesize();
})();
