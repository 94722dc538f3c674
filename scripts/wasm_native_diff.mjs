// Per-frame joint difference between the WebAssembly module and the native CLI on the default
// request (the one wasm/tests/synthesis.test.mjs compares; its test reports only the maximum).
// usage (after the README's set-up): NODE_PATH=/usr/share/nodejs node scripts/wasm_native_diff.mjs [--no-optimize]
// Prints the worst frame / joint, then per frame the max over all 55 joints and over the 22 body joints (m).
import { readFileSync, mkdtempSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import os from 'node:os';
import path from 'node:path';
import { create } from '../wasm/index.mjs';
import { cli, defaultRoom, defaultRequest, defaultCliArgs } from '../wasm/tests/common.mjs';

const optimize = !process.argv.includes('--no-optimize');
const dir = mkdtempSync(path.join(os.tmpdir(), 'lm-diff-'));
const lm = await create();
execFileSync(cli, ['synthesize', ...defaultCliArgs, ...(optimize ? [] : ['--no-optimize']), '--json',
  '--out', path.join(dir, 'n.glb'), '--motion-json', path.join(dir, 'n.json')]);
const nat = JSON.parse(readFileSync(path.join(dir, 'n.json'), 'utf8'));
const room = lm.generateRoom(defaultRoom);
const res = room.synthesize({ ...defaultRequest, optimize });
const p = new Float32Array(169);
let worst = { d: 0 };
const rows = [];
for (let f = 0; f < res.frames; ++f) {
  p.set(nat.t[f], 0); p.set(nat.r[f], 3); p.set(nat.pose[f], 9); p.set(nat.hands[f], 135); p.set(nat.beta, 159);
  const j = lm.poseBody(p).joints;
  let all = 0, body = 0;
  for (let k = 0; k < 165; ++k) {
    const d = Math.abs(j[k] - res.joints[f * 165 + k]);
    all = Math.max(all, d);
    if (k < 66) body = Math.max(body, d);
    if (d > worst.d) worst = { d, frame: f, joint: Math.floor(k / 3) };
  }
  rows.push(`${f}: ${all.toExponential(1)} ${body.toExponential(1)}`);
}
console.log(`${worst.d === 0 ? 'identical joints (0 m)' : `worst ${worst.d.toExponential(2)} m at frame ${worst.frame}, joint ${worst.joint}`}; ${res.frames} frames, sub-goal frames ${res.subgoals.map((s) => s.frame).join(',')}`);
console.log(rows.join('\n'));
res.dispose();
room.dispose();
lm.dispose();
