#!/usr/bin/env node
// Times the default request (room 7, door → across the room, 3 segments ≈ 6 s of motion; the same
// as wasm/tests/common.mjs) in WebAssembly and prints one JSON object:
//   { "synth_6s_wasm_s", "synth_6s_wasm_call_s", "scene_prep_wasm_s", "create_wasm_s",
//     "wasm_bytes", "glue_bytes", "weights_bytes", "frames", ["synth_6s_native_s", "wasm_over_native"] }
// synth_6s_wasm_s is the core's own synthesis timer (timings_s.synthesize, the number
// `longmotion synthesize --json` reports natively); _call_s adds scoring and the JS copies.
// Best of --repeat N runs (default 1). --native [CLI] also runs the native CLI (default
// build/longmotion) on the same request, alternating with the wasm runs, for a same-machine ratio.
// Weights: $LONGMOTION_MODELS or <repo>/models (as index.mjs).
import { statSync, readFileSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import os from 'node:os';
import { create } from './index.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..');
const args = process.argv.slice(2);
let repeat = 1, native = null, requestsFile = null, roomSeed = 7;
for (let i = 0; i < args.length; ++i) {
  if (args[i] === '--repeat') repeat = Math.max(1, parseInt(args[++i], 10) || 1);
  else if (args[i] === '--requests') requestsFile = args[++i];
  else if (args[i] === '--room') roomSeed = parseInt(args[++i], 10) || 0;
  else if (args[i] === '--native') native = args[i + 1] && !args[i + 1].startsWith('--') ? args[++i] : path.join(root, 'build/longmotion');
  else if (args[i] === '--help' || args[i] === '-h') {
    process.stdout.write('usage: node wasm/bench.mjs [--repeat N] [--native [CLI]] [--room SEED --requests FILE.json]\n' +
      '  --requests: a JSON array of { name, start, end, via?, seed? } run in generated room SEED (default 7);\n' +
      '  prints { runs: [{ request, frames, synthesize_s, plan_s, cvae_s, route_pose_s, optimize_s, optimize_phases_s, call_s }], ... }\n' +
      '  (longmotion bench uses it for its WebAssembly rows)\n');
    process.exit(0);
  } else {
    process.stderr.write(`bench.mjs: unknown argument '${args[i]}'\n`);
    process.exit(2);
  }
}
const modelsDir = process.env.LONGMOTION_MODELS ?? path.join(root, 'models');
const request = { start: [0.5, 4.63], end: [2.9, 1.0], seed: 1 };
const cliArgs = ['synthesize', '--room', '7', '--start', '0.5,4.63', '--end', '2.9,1.0', '--seed', '1', '--json',
  '--out', path.join(os.tmpdir(), `lm-bench-${process.pid}.glb`)];

const now = () => performance.now() / 1000;
let t = now();
const lm = await create();
const createS = now() - t;
t = now();
const room = lm.generateRoom(requestsFile ? roomSeed : 7);
const prepS = now() - t;
const r4 = (x) => Math.round(x * 1e4) / 1e4;
const wasmFile = new URL(lm.moduleUrl.replace(/\.mjs$/, '.wasm'));
const sizes = () => ({
  wasm_bytes: statSync(wasmFile).size,
  glue_bytes: statSync(new URL(lm.moduleUrl)).size,
  weights_bytes: ['pose_prior', 'route_ours', 'pose_ours', 'cvae_ours', 'motion_db'].reduce((s, n) => s + statSync(path.join(modelsDir, `${n}.safetensors`)).size, 0),
});

if (requestsFile) {
  // the requests of `longmotion bench`, best of `repeat` by the core's own synthesis timer
  const runs = [];
  for (const r of JSON.parse(readFileSync(requestsFile, 'utf8'))) {
    let bestRun = null;
    for (let i = 0; i < repeat; ++i) {
      t = now();
      const res = lm.synthesize({ start: r.start, end: r.end, via: r.via ?? [], seed: r.seed ?? 1, locomotion: r.locomotion ?? 'matching' });
      const call = now() - t, ts = res.metrics.timings_s;
      if (!bestRun || ts.synthesize < bestRun.synthesize_s)
        bestRun = { request: r.name, frames: res.frames, synthesize_s: r4(ts.synthesize), plan_s: r4(ts.plan), cvae_s: r4(ts.subgoals),
          route_pose_s: r4(ts.segments), optimize_s: r4(ts.optimize), call_s: r4(call),
          ...(ts.optimize_phases ? { optimize_phases_s: ts.optimize_phases } : {}) };
      res.dispose();
    }
    runs.push(bestRun);
  }
  process.stdout.write(JSON.stringify({ runs, create_wasm_s: r4(createS), scene_prep_wasm_s: r4(prepS), ...sizes(), repeat }) + '\n');
  room.dispose();
  lm.dispose();
  process.exit(0);
}

let best = Infinity, bestCall = Infinity, bestNative = Infinity, frames = 0;
for (let i = 0; i < repeat; ++i) {
  t = now();
  const res = lm.synthesize(request);
  bestCall = Math.min(bestCall, now() - t);
  best = Math.min(best, res.metrics.timings_s.synthesize);
  frames = res.frames;
  res.dispose();
  if (native) {
    const j = JSON.parse(execFileSync(native, cliArgs, { encoding: 'utf8', env: { ...process.env, LONGMOTION_MODELS: modelsDir } }));
    bestNative = Math.min(bestNative, j.timings_s.synthesize);
  }
}
const out = {
  synth_6s_wasm_s: r4(best),
  synth_6s_wasm_call_s: r4(bestCall),
  scene_prep_wasm_s: r4(prepS),
  create_wasm_s: r4(createS),
  ...sizes(),
  frames,
  repeat,
};
if (native) {
  out.synth_6s_native_s = r4(bestNative);
  out.wasm_over_native = Math.round((best / bestNative) * 100) / 100;
}
room.dispose();
lm.dispose();
process.stdout.write(JSON.stringify(out) + '\n');
