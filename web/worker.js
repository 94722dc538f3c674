// The synthesis worker: the longmotion package (wasm + weights) runs here so the page stays
// responsive. Messages in: { id, type, ...args }; out: { id, ok, ...result } or { id, ok: false,
// error }, plus { id, type: 'progress', stage, fraction } during a synthesis.
//   init {}                      → { body, version, seconds }
//   room { seed }                → scene reply (info + mesh, transferred)
//   load { bytes, name, format, up, scale } → scene reply
//   synthesize { request, cancel? (Int32Array on a SharedArrayBuffer: 1 = cancel) } → result reply
//   glb {} / json {}             → bytes of the last result (with the scene) / motion JSON text
//   stature { beta }             → { stature } of the rest body at that shape (metres)
import { create } from '../wasm/index.mjs';

const workerStart = performance.now();
// loading starts as soon as the worker runs (index.html creates it before three.js loads)
const lmPromise = create();
lmPromise.catch(() => {}); // reported by the init message
let lm = null;
let scene = null;
let result = null;

function sceneReply(s, seconds) {
  const mesh = s.mesh();
  return {
    reply: { info: s.info, name: s.name, seconds, mesh },
    transfer: [mesh.positions.buffer, mesh.indices.buffer, mesh.faceObject.buffer],
  };
}

function setScene(s) {
  if (result) { result.dispose(); result = null; }
  if (scene) scene.dispose();
  scene = s;
}

function stature(beta) {
  // rest pose: zero translation, identity rotations (6D = the first two columns of I, flattened
  // row by row: 1 0 / 0 1 / 0 0), zero hands; stature = height of the rest body
  const p = new Float32Array(169);
  p[3] = 1; p[6] = 1;
  for (let j = 0; j < 21; ++j) { p[9 + 6 * j] = 1; p[9 + 6 * j + 3] = 1; }
  for (let i = 0; i < 10; ++i) p[159 + i] = beta[i] ?? 0;
  const v = lm.poseBody(p).vertices;
  let lo = Infinity, hi = -Infinity;
  for (let i = 1; i < v.length; i += 3) { if (v[i] < lo) lo = v[i]; if (v[i] > hi) hi = v[i]; }
  return hi - lo;
}

const handlers = {
  async init() {
    lm = await lmPromise;
    return { reply: { body: lm.body, version: lm.version, seconds: (performance.now() - workerStart) / 1000 } };
  },
  room({ seed }) {
    const t0 = performance.now();
    const s = lm.generateRoom(seed);
    setScene(s);
    return sceneReply(s, (performance.now() - t0) / 1000);
  },
  load({ bytes, name, format, up, scale }) {
    const t0 = performance.now();
    const s = lm.loadScene(new Uint8Array(bytes), { format, up, scale, name });
    setScene(s);
    return sceneReply(s, (performance.now() - t0) / 1000);
  },
  synthesize({ request, cancel }, id) {
    if (!scene) throw new Error('no scene: generate a room or open a file first');
    if (result) { result.dispose(); result = null; }
    const t0 = performance.now();
    let last = 0;
    const res = scene.synthesize(request, {
      onProgress(stage, fraction) {
        const now = performance.now();
        if (now - last > 50 || fraction >= 1) { // at most ~20 messages a second
          last = now;
          postMessage({ id, type: 'progress', stage, fraction });
        }
        return !(cancel && Atomics.load(cancel, 0) === 1);
      },
    });
    const seconds = (performance.now() - t0) / 1000;
    result = res;
    const t1 = performance.now();
    const glb = res.toGLB({ scene: false, subgoals: true });
    const joints = res.joints;
    const pelvis = new Float32Array(res.frames * 3);
    for (let f = 0; f < res.frames; ++f) for (let k = 0; k < 3; ++k) pelvis[3 * f + k] = joints[f * 165 + k];
    const path = new Float32Array(res.path);
    return {
      reply: {
        frames: res.frames, fps: res.fps, metrics: res.metrics, subgoals: res.subgoals, sit: res.sit ?? null,
        path, pelvis, glb, seconds, exportSeconds: (performance.now() - t1) / 1000,
      },
      transfer: [glb.buffer, pelvis.buffer, path.buffer],
    };
  },
  glb() {
    if (!result) throw new Error('no motion yet');
    const b = result.toGLB({ scene: true, subgoals: true });
    return { reply: { bytes: b }, transfer: [b.buffer] };
  },
  json() {
    if (!result) throw new Error('no motion yet');
    return { reply: { text: result.toJSON() } };
  },
  stature({ beta }) {
    return { reply: { stature: stature(beta) } };
  },
};

// Messages are handled one at a time, in order (synthesize is synchronous anyway).
let queue = Promise.resolve();
self.onmessage = (e) => {
  const { id, type, ...args } = e.data;
  queue = queue.then(async () => {
    try {
      if (!handlers[type]) throw new Error(`unknown message ${type}`);
      if (!lm && type !== 'init') throw new Error('the WebAssembly module is not loaded yet');
      const { reply, transfer = [] } = await handlers[type](args, id);
      postMessage({ id, ok: true, ...reply }, transfer);
    } catch (err) {
      // an abort of the wasm module (out of memory, a trap) leaves it unusable: the page restarts us
      const fatal = err instanceof WebAssembly.RuntimeError || /^(Aborted|RuntimeError)/.test(String(err && err.message));
      postMessage({ id, ok: false, error: (err && err.message) || String(err), errorName: err && err.name, fatal });
    }
  });
};
