// longmotion — the JavaScript API (Node ≥ 18 and browsers, main thread or Web Worker).
// Long-term 3D human motion in 3D scenes (Wang et al., CVPR 2021), the same C++ core as the CLI
// compiled to WebAssembly. Everything runs synchronously inside the calling thread: use a Web
// Worker in pages (postMessage from onProgress).
//
//   import { create } from 'longmotion';            // or './wasm/index.mjs'
//   const lm = await create();                       // Node: weights from <repo>/models or $LONGMOTION_MODELS
//   const room = lm.generateRoom(7);                 // or lm.loadScene(bytes, { format: 'glb' })
//   const res = lm.synthesize({ start: [0.5, 4.63], end: [2.9, 1.0] }, { onProgress: (s, f) => {} });
//   res.frames; res.params.t; res.joints; res.vertices(0); res.toGLB(); res.toJSON();
//   res.dispose(); room.dispose(); lm.dispose();
//
// Errors are thrown as LongMotionError (an Error) whose message is what the CLI prints after
// "longmotion: error: "; a failed call leaves the instance usable. See index.d.ts for the types.

const isNode = typeof process === 'object' && process !== null && !!(process.versions && process.versions.node);

export class LongMotionError extends Error {
  constructor(message) {
    super(message);
    this.name = 'LongMotionError';
  }
}

const fail = (msg) => { throw new LongMotionError(msg); };

// ------------------------------------------------------------------ loading

// Where the built module is looked for, in order: options.moduleUrl, $LONGMOTION_WASM_DIR (Node),
// ./dist/ (copied there by the CMake build), ../build-wasm/wasm/ (the build folder of a checkout).
function moduleCandidates(options) {
  const c = [];
  if (options.moduleUrl) c.push(new URL(String(options.moduleUrl), import.meta.url));
  if (isNode && process.env.LONGMOTION_WASM_DIR) c.push(new URL('longmotion.mjs', pathToDirUrl(process.env.LONGMOTION_WASM_DIR)));
  c.push(new URL('./dist/longmotion.mjs', import.meta.url));
  c.push(new URL('../build-wasm/wasm/longmotion.mjs', import.meta.url));
  return c;
}

function pathToDirUrl(p) {
  let s = String(p).replace(/\\/g, '/');
  if (!s.endsWith('/')) s += '/';
  if (!s.startsWith('/')) s = process.cwd().replace(/\\/g, '/') + '/' + s;
  return new URL('file://' + s.split('/').map(encodeURIComponent).join('/'));
}

async function readUrl(url) {
  if (isNode && url.protocol === 'file:') {
    const { readFile } = await import('node:fs/promises');
    const b = await readFile(url);
    return new Uint8Array(b.buffer, b.byteOffset, b.byteLength);
  }
  const r = await fetch(url);
  if (!r.ok) fail(`${url.href}: HTTP ${r.status}`);
  return new Uint8Array(await r.arrayBuffer());
}

async function exists(url) {
  if (isNode && url.protocol === 'file:') {
    const { access } = await import('node:fs/promises');
    try { await access(url); return true; } catch { return false; }
  }
  return true; // browsers: try the import
}

async function loadFactory(options) {
  const tried = [];
  for (const url of moduleCandidates(options)) {
    if (!(await exists(url))) { tried.push(url.href); continue; }
    try {
      const mod = await import(url.href);
      return { factory: mod.default, url };
    } catch (e) {
      tried.push(`${url.href} (${e && e.message})`);
    }
  }
  fail(`cannot find the WebAssembly module longmotion.mjs (build it: see README); tried ${tried.join(', ')}`);
}

const weightFiles = {
  prior: 'pose_prior.safetensors', route: 'route_ours.safetensors', pose: 'pose_ours.safetensors', cvae: 'cvae_ours.safetensors',
  motion: 'motion_db.safetensors',
};

function bytesOf(x, what) {
  if (x instanceof Uint8Array) return x;
  if (x instanceof ArrayBuffer) return new Uint8Array(x);
  if (ArrayBuffer.isView(x)) return new Uint8Array(x.buffer, x.byteOffset, x.byteLength);
  fail(`${what}: expected an ArrayBuffer or Uint8Array, got ${describe(x)}`);
}

function describe(x) {
  if (x === null) return 'null';
  if (Array.isArray(x)) return 'an array';
  if (typeof x === 'number' && Number.isNaN(x)) return 'NaN';
  if (typeof x === 'object') return (x.constructor && x.constructor.name) || 'an object';
  return `${typeof x} ${String(x).slice(0, 40)}`;
}

// Default weights: Node reads <package>/../models (the repository's models/) or $LONGMOTION_MODELS;
// browsers fetch from options.modelsUrl or ../models/ next to the package.
async function defaultWeights(options) {
  let base;
  if (options.modelsUrl) base = new URL(String(options.modelsUrl).replace(/\/?$/, '/'), import.meta.url);
  else if (isNode && process.env.LONGMOTION_MODELS) base = pathToDirUrl(process.env.LONGMOTION_MODELS);
  else base = new URL('../models/', import.meta.url);
  const out = {};
  for (const [k, f] of Object.entries(weightFiles)) {
    try {
      out[k] = await readUrl(new URL(f, base));
    } catch (e) {
      fail(`weights: cannot read ${new URL(f, base).href}${isNode ? ' (set LONGMOTION_MODELS or pass weights)' : ''}: ${e.message}`);
    }
  }
  return { weights: out, source: isNode && base.protocol === 'file:' ? decodeURIComponent(base.pathname).replace(/\/$/, '') : base.href };
}

/**
 * Instantiates the WebAssembly module and loads the weights.
 * options: { wasmBinary?, weights?: { prior, route, pose, cvae }, moduleUrl?, modelsUrl? }.
 */
export async function create(options = {}) {
  if (options === null || typeof options !== 'object') fail(`create: options must be an object, got ${describe(options)}`);
  const { factory, url } = await loadFactory(options);
  const init = {
    locateFile: (f) => new URL(f, url).href,
    print: () => {},
    printErr: (s) => { if (isNode) process.stderr.write(s + '\n'); else console.warn(s); },
  };
  if (options.wasmBinary !== undefined) init.wasmBinary = bytesOf(options.wasmBinary, 'create: wasmBinary');
  else if (isNode) init.wasmBinary = await readUrl(new URL('longmotion.wasm', url)); // toolchain P3
  let weights, source;
  if (options.weights !== undefined) {
    if (options.weights === null || typeof options.weights !== 'object') fail(`create: weights must be { prior, route, pose, cvae, motion }, got ${describe(options.weights)}`);
    weights = {};
    for (const k of Object.keys(weightFiles)) {
      if (options.weights[k] === undefined) fail(`create: weights.${k} is missing (expected the bytes of ${weightFiles[k]})`);
      weights[k] = bytesOf(options.weights[k], `create: weights.${k}`);
    }
    source = options.weightsName ? String(options.weightsName) : 'weights';
  } else {
    ({ weights, source } = await defaultWeights(options));
  }
  const mod = await factory(init);
  if (options.trace) mod.setTrace(true); // per-stage checksums on stderr (core/include/longmotion/trace.h)
  const m = unwrap(mod.createModels(weights.prior, weights.route, weights.pose, weights.cvae, weights.motion, source));
  return new LongMotion(mod, m.id, source, url);
}

function unwrap(r) {
  if (r && typeof r === 'object' && typeof r.error === 'string') throw new LongMotionError(r.error);
  return r;
}

// ------------------------------------------------------------------ validation

const finite = (v) => typeof v === 'number' && Number.isFinite(v);
const MAX_COORD = 1e4; // m

function checkPoint(p, what, allowHeading) {
  if (!Array.isArray(p) && !ArrayBuffer.isView(p)) fail(`request: ${what} must be [x, z${allowHeading ? ', headingDeg?' : ''}], got ${describe(p)}`);
  const n = p.length;
  if (n < 2 || n > (allowHeading ? 3 : 2)) fail(`request: ${what} must have ${allowHeading ? '2 or 3' : '2'} numbers ([x, z${allowHeading ? ', headingDeg' : ''}]), got ${n}`);
  const names = ['x', 'z', 'headingDeg'];
  const out = [];
  for (let i = 0; i < n; ++i) {
    const v = p[i];
    if (!finite(v)) fail(`request: ${what} ${names[i]} must be a finite number, got ${describe(v)}`);
    if (i < 2 && Math.abs(v) > MAX_COORD) fail(`request: ${what} ${names[i]} = ${v} is out of range (|value| <= ${MAX_COORD} m)`);
    if (i === 2 && Math.abs(v) > 3600) fail(`request: ${what} headingDeg = ${v} is out of range (|value| <= 3600)`);
    out.push(v);
  }
  return out;
}

const requestKeys = new Set(['start', 'end', 'via', 'action', 'beta', 'seed', 'candidates', 'optimize', 'footLock', 'locomotion', 'snap', 'interp', 'scene', 'steps']);

// A script: the CLI grammar as a string ("sit@x,z:s; walk@x,z"; the core checks it), or
// [{ action: 'walk' | 'sit' | 'lie', at | to: [x, z], seconds? }].
function checkSteps(steps) {
  if (typeof steps === 'string') return steps;
  if (!Array.isArray(steps) || steps.length === 0) fail(`request: steps must be a non-empty array of { action, at | to, seconds? } or a string like "sit@1,2:3; walk@3,1", got ${describe(steps)}`);
  if (steps.length > 32) fail(`request: steps has ${steps.length} steps (at most 32)`);
  return steps.map((s, i) => {
    if (s === null || typeof s !== 'object' || Array.isArray(s)) fail(`request: steps[${i}] must be an object { action, at | to, seconds? }, got ${describe(s)}`);
    for (const k of Object.keys(s)) if (!['action', 'at', 'to', 'seconds'].includes(k)) fail(`request: steps[${i}]: unknown field '${k}' (action, at, to, seconds)`);
    if (s.action !== 'walk' && s.action !== 'sit' && s.action !== 'lie') fail(`request: steps[${i}].action must be 'walk', 'sit' or 'lie', got ${describe(s.action)}`);
    const p = s.at !== undefined ? s.at : s.to;
    if (p === undefined) fail(`request: steps[${i}] needs at (sit, lie) or to (walk)`);
    const out = { action: s.action, at: checkPoint(p, `steps[${i}].${s.at !== undefined ? 'at' : 'to'}`, false) };
    if (s.seconds !== undefined) {
      if (!finite(s.seconds) || s.seconds < 0 || s.seconds > 60) fail(`request: steps[${i}].seconds must be a number in [0, 60], got ${describe(s.seconds)}`);
      out.seconds = s.seconds;
    }
    return out;
  });
}

function normalizeRequest(q) {
  if (q === null || typeof q !== 'object' || Array.isArray(q)) fail(`request: must be an object { start, end, ... }, got ${describe(q)}`);
  for (const k of Object.keys(q)) if (!requestKeys.has(k)) fail(`request: unknown field '${k}' (known: ${[...requestKeys].join(', ')})`);
  if (q.start === undefined) fail('request: start [x, z, headingDeg?] is required');
  if (q.end === undefined && q.steps === undefined) fail('request: end [x, z, headingDeg?] (or steps) is required');
  const r = { start: checkPoint(q.start, 'start', true) };
  if (q.end !== undefined) r.end = checkPoint(q.end, 'end', true);
  if (q.steps !== undefined) r.steps = checkSteps(q.steps);
  if (q.via !== undefined && q.via !== null) {
    if (!Array.isArray(q.via)) fail(`request: via must be an array of [x, z] points, got ${describe(q.via)}`);
    if (q.via.length > 64) fail(`request: via has ${q.via.length} points (at most 64)`);
    r.via = q.via.map((p, i) => checkPoint(p, `via[${i}]`, false));
  }
  const action = q.action === undefined ? 'walk' : q.action;
  if (action !== 'walk' && action !== 'sit' && action !== 'lie') fail(`request: action must be 'walk', 'sit' or 'lie', got ${typeof action === 'string' ? `'${action}'` : describe(action)}`);
  r.action = action;
  if (q.beta !== undefined && q.beta !== null) {
    if (!Array.isArray(q.beta) && !ArrayBuffer.isView(q.beta)) fail(`request: beta must be an array of 10 numbers, got ${describe(q.beta)}`);
    if (q.beta.length !== 10) fail(`request: beta must have 10 numbers, got ${q.beta.length}`);
    r.beta = Array.from(q.beta, (v, i) => {
      if (!finite(v)) fail(`request: beta[${i}] must be a finite number, got ${describe(v)}`);
      if (Math.abs(v) > 5) fail(`request: beta[${i}] = ${v} is out of range [-5, 5]`);
      return v;
    });
  }
  if (q.seed !== undefined) {
    if (!Number.isSafeInteger(q.seed) || q.seed < 0) fail(`request: seed must be an integer in 0..2^53-1, got ${describe(q.seed)}`);
    r.seed = q.seed;
  }
  if (q.candidates !== undefined) {
    if (!Number.isInteger(q.candidates) || q.candidates < 1 || q.candidates > 64) fail(`request: candidates must be an integer in 1..64, got ${describe(q.candidates)}`);
    r.candidates = q.candidates;
  }
  if (q.snap !== undefined) {
    if (!finite(q.snap) || q.snap < 0 || q.snap > 2) fail(`request: snap must be a number of metres in [0, 2], got ${describe(q.snap)}`);
    r.snap = q.snap;
  }
  if (q.locomotion !== undefined) {
    if (q.locomotion !== 'matching' && q.locomotion !== 'networks') fail(`request: locomotion must be 'matching' or 'networks', got ${typeof q.locomotion === 'string' ? `'${q.locomotion.slice(0, 40)}'` : describe(q.locomotion)}`);
    r.locomotion = q.locomotion;
  }
  for (const k of ['optimize', 'footLock', 'interp'])
    if (q[k] !== undefined) {
      if (typeof q[k] !== 'boolean') fail(`request: ${k} must be a boolean, got ${describe(q[k])}`);
      r[k] = q[k];
    }
  return r;
}

// ------------------------------------------------------------------ objects

const finalizer = typeof FinalizationRegistry === 'function'
  ? new FinalizationRegistry(({ inst, kind, id }) => inst._free(kind, id))
  : null;

class LongMotion {
  constructor(mod, modelsId, source, url) {
    this._mod = mod;
    this._modelsId = modelsId;
    this._live = new Map(); // id → 'scene' | 'result' (ids only, so the finalizer can still run)
    this._current = null;
    this._faces = null;
    /** where the weights came from */
    this.modelsSource = source;
    /** URL of the loaded longmotion.mjs */
    this.moduleUrl = url.href;
    /** package / core version */
    this.version = mod.version;
    const b = mod.bodyInfo();
    /** the default body: { name, joints: 55, vertices, faces: count, stature_m } */
    this.body = { name: b.name, joints: b.joints, vertices: b.vertices, faces: b.faces, stature_m: b.stature_m };
  }

  _check() { if (!this._mod) fail('longmotion: this instance was disposed'); }

  _free(kind, id) {
    if (!this._mod || !this._live.has(id)) return;
    this._live.delete(id);
    if (kind === 'scene') this._mod.disposeScene(id);
    else this._mod.disposeResult(id);
  }

  _track(obj, kind, id) {
    this._live.set(id, kind);
    if (finalizer) finalizer.register(obj, { inst: this, kind, id }, obj);
  }

  /** Triangles of the default body (Uint32Array, F×3), to draw vertices(frame). */
  bodyFaces() {
    this._check();
    if (!this._faces) this._faces = this._mod.bodyFaces();
    return this._faces.slice();
  }

  /**
   * Loads a scene from file bytes. options: { format: 'glb'|'gltf'|'obj'|'ply', up: 'y'|'z', scale, name }.
   * The format defaults to the name's extension, else 'glb' when the bytes start with "glTF".
   * Builds the SDF, contact index and walkable map (a few seconds for a room). Becomes the current scene.
   */
  loadScene(bytes, options = {}) {
    this._check();
    if (options === null || typeof options !== 'object') fail(`loadScene: options must be an object, got ${describe(options)}`);
    const data = bytesOf(bytes, 'loadScene: bytes');
    let format = options.format;
    const name0 = options.name !== undefined ? String(options.name) : undefined;
    if (format === undefined && name0) {
      const m = /\.([A-Za-z]+)$/.exec(name0);
      if (m) format = m[1].toLowerCase();
    }
    if (format === undefined && data.length >= 4 && data[0] === 0x67 && data[1] === 0x6c && data[2] === 0x54 && data[3] === 0x46) format = 'glb';
    if (format === undefined) fail("loadScene: options.format is required ('glb', 'gltf', 'obj' or 'ply')");
    if (typeof format !== 'string' || !['glb', 'gltf', 'obj', 'ply'].includes(format.toLowerCase()))
      fail(`loadScene: format must be 'glb', 'gltf', 'obj' or 'ply', got ${typeof format === 'string' ? `'${format}'` : describe(format)}`);
    format = format.toLowerCase();
    const up = options.up === undefined ? 'y' : options.up;
    if (up !== 'y' && up !== 'z') fail(`loadScene: up must be 'y' or 'z', got ${typeof up === 'string' ? `'${up}'` : describe(up)}`);
    const scale = options.scale === undefined ? 1 : options.scale;
    if (!finite(scale) || scale < 1e-4 || scale > 1e4) fail(`loadScene: scale must be a number in [1e-4, 1e4], got ${describe(scale)}`);
    let name = name0 ?? `scene.${format}`;
    if (!name.toLowerCase().endsWith('.' + format)) name += '.' + format;
    const r = unwrap(this._mod.loadScene(data, name, up, scale));
    return this._scene(r);
  }

  /** A generated room (parametric furniture; same seed → same room). Becomes the current scene. */
  generateRoom(seed = 1) {
    this._check();
    if (!Number.isSafeInteger(seed) || seed < 0) fail(`generateRoom: seed must be an integer in 0..2^53-1, got ${describe(seed)}`);
    return this._scene(unwrap(this._mod.generateRoom(seed)));
  }

  _scene(r) {
    const s = new Scene(this, r.id, r.info);
    this._track(s, 'scene', r.id);
    this._current = new WeakRef(s);
    return s;
  }

  /**
   * Synthesizes a motion. request: { start: [x, z, headingDeg?], end: [x, z, headingDeg?], via?, action?,
   * beta?, seed?, candidates?, optimize?, interp?, scene? }; options: { onProgress?(stage, fraction) → false
   * cancels, scene? }. The scene is request.scene, else options.scene, else the last loaded/generated one.
   */
  synthesize(request, options = {}) {
    this._check();
    if (options === null || typeof options !== 'object') fail(`synthesize: options must be an object, got ${describe(options)}`);
    const q = normalizeRequest(request);
    const onProgress = options.onProgress;
    if (onProgress !== undefined && typeof onProgress !== 'function') fail(`synthesize: onProgress must be a function, got ${describe(onProgress)}`);
    let scene = (request && request.scene) || options.scene;
    if (scene === undefined || scene === null) {
      scene = this._current && this._current.deref();
      if (!scene || scene.disposed) fail('synthesize: no scene (call loadScene or generateRoom first, or pass request.scene)');
    }
    if (!(scene instanceof Scene) || scene._inst !== this) fail('synthesize: scene must be a Scene of this instance');
    if (scene.disposed) fail(`synthesize: scene '${scene.name}' was disposed`);
    let thrown = null;
    const cb = onProgress
      ? (stage, f) => {
          try {
            return onProgress(stage, f) !== false;
          } catch (e) {
            thrown = e;
            return false; // C++ unwinds cleanly, then the callback's error is rethrown
          }
        }
      : undefined;
    const r = this._mod.synthesize(this._modelsId, scene.id, q, cb);
    if (thrown) throw thrown;
    unwrap(r);
    const res = new Result(this, r, scene);
    this._track(res, 'result', r.id);
    return res;
  }

  /** Poses the default body: params Float32Array(169) = t 3, r 6, pose 126, hands 24, beta 10. */
  poseBody(params) {
    this._check();
    return unwrap(this._mod.poseBody(params instanceof Float32Array ? params : Float32Array.from(params)));
  }

  /** WebAssembly heap size, bytes in use by malloc and live objects: { heapBytes, allocatedBytes, scenes, models, results }. */
  memory() {
    this._check();
    return this._mod.liveHandles();
  }

  /** Frees the models and every scene and result of this instance; the instance is unusable after. */
  dispose() {
    if (!this._mod) return;
    for (const [id, kind] of [...this._live]) this._free(kind, id);
    this._mod.disposeModels(this._modelsId);
    this._mod = null;
  }
}

class Scene {
  constructor(inst, id, info) {
    this._inst = inst;
    this.id = id;
    this.disposed = false;
    /** scene summary: name, triangles, boundsMin/Max, objects, seats, beds, room (generated rooms: door, targets) */
    this.info = info;
    this.name = info.name;
  }
  /** Triangle soup for drawing: { positions: Float32Array V×3, indices: Uint32Array F×3, faceObject: Int32Array F }. */
  mesh() {
    this._alive();
    return unwrap(this._inst._mod.sceneMesh(this.id));
  }
  /** lm.synthesize(request, options) in this scene. */
  synthesize(request, options = {}) {
    this._alive();
    return this._inst.synthesize({ ...request, scene: this }, options);
  }
  _alive() {
    this._inst._check();
    if (this.disposed) fail(`scene '${this.name}' was disposed`);
  }
  dispose() {
    if (this.disposed) return;
    this.disposed = true;
    if (finalizer) finalizer.unregister(this);
    this._inst._free('scene', this.id);
  }
}

class Result {
  constructor(inst, r, scene) {
    this._inst = inst;
    this.id = r.id;
    this.disposed = false;
    this.scene = scene;
    /** number of frames F and the frame rate (30) */
    this.frames = r.frames;
    this.fps = r.fps;
    /** the CLI's `synthesize --json` keys: non_collision, contact, foot_skate_mps, goal_err_m, sit_success, timings_s, ... */
    this.metrics = r.metrics;
    /** sub-goal bodies: [{ frame, t: [x, y, z] }] (start, sub-goals, end) */
    this.subgoals = r.subgoals;
    /** planned floor route, Float32Array of (x, z) pairs */
    this.path = r.path;
    /** the seat used (action 'sit'): { seated: [x, z], headingDeg, seatHeight, approach: [x, z] } */
    this.sit = r.sit;
    /** per-frame parameters, row-major Float32Arrays: t F×3, r F×6 (6D), pose F×126 (21 joints × 6D), hands F×24, beta 10 */
    this.params = unwrap(inst._mod.resultParams(r.id));
    this._joints = null;
  }
  _alive() {
    this._inst._check();
    if (this.disposed) fail('result was disposed');
  }
  /** joints, Float32Array F×55×3 (world metres; computed on first access) */
  get joints() {
    if (!this._joints) {
      this._alive();
      this._joints = unwrap(this._inst._mod.resultJoints(this.id));
    }
    return this._joints;
  }
  /** posed vertices of one frame, Float32Array V×3 (triangles: lm.bodyFaces()) */
  vertices(frame) {
    this._alive();
    if (!Number.isInteger(frame) || frame < 0 || frame >= this.frames) fail(`vertices: frame must be an integer in 0..${this.frames - 1}, got ${describe(frame)}`);
    return unwrap(this._inst._mod.resultVertices(this.id, frame));
  }
  /** GLB bytes (Uint8Array): animated body + scene + gray sub-goal bodies (options { scene: true, subgoals: true }) */
  toGLB(options = {}) {
    this._alive();
    if (options === null || typeof options !== 'object') fail(`toGLB: options must be an object, got ${describe(options)}`);
    return unwrap(this._inst._mod.resultGlb(this.id, options.scene !== false, options.subgoals !== false));
  }
  /** the motion JSON text (format "longmotion.motion" v1, docs/motion-json.md), as `synthesize --motion-json` writes it */
  toJSON() {
    this._alive();
    return unwrap(this._inst._mod.resultJson(this.id));
  }
  dispose() {
    if (this.disposed) return;
    this.disposed = true;
    if (finalizer) finalizer.unregister(this);
    this._inst._free('result', this.id);
  }
}

export default create;
