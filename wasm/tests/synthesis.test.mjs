// The JS package (wasm/index.mjs): a full default synthesis in a generated room, compared with the
// native CLI on the same request and seed (joints within 1e-4 m, same metrics).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, mkdtempSync, existsSync } from 'node:fs';
import { execFile, spawnSync } from 'node:child_process';
import path from 'node:path';
import os from 'node:os';

import { create } from '../index.mjs';
import { root, cli, modelsDir, noWeights, defaultRoom, defaultRequest, defaultCliArgs, shortRequest } from './common.mjs';

let lm;
before(async () => { if (!noWeights) lm = await create(); });
after(() => lm && lm.dispose());

function runCli(args) {
  return new Promise((resolve, reject) => {
    execFile(cli, args, { env: { ...process.env, LONGMOTION_MODELS: modelsDir }, maxBuffer: 64 << 20 }, (err, stdout, stderr) =>
      err ? reject(new Error(`${cli} ${args.join(' ')}: ${err.message}\n${stderr}`)) : resolve(stdout));
  });
}

// Joints of the native motion JSON posed with the wasm body (itself checked against the native
// body in body.test.mjs) vs the wasm result's joints: the largest difference (m) over `frames`.
function jointDiff(nat, res, frames) {
  const p = new Float32Array(169);
  let maxErr = 0;
  for (const f of frames) {
    p.set(nat.t[f], 0); p.set(nat.r[f], 3); p.set(nat.pose[f], 9); p.set(nat.hands[f], 135); p.set(nat.beta, 159);
    const j = lm.poseBody(p).joints;
    for (let k = 0; k < 165; ++k) maxErr = Math.max(maxErr, Math.abs(j[k] - res.joints[f * 165 + k]));
  }
  return maxErr;
}
const range = (n) => Array.from({ length: n }, (_, i) => i);

// Parameters of the native motion JSON (numbers printed exactly, shortest round trip) against the
// wasm result's, bit for bit: the number of floats that differ and the first one.
function paramDiff(nat, res) {
  let n = 0, first = null;
  for (const [k, w] of [['t', 3], ['r', 6], ['pose', 126], ['hands', 24]])
    for (let f = 0; f < res.frames; ++f)
      for (let i = 0; i < w; ++i)
        if (Math.fround(nat[k][f][i]) !== res.params[k][f * w + i]) {
          ++n;
          first ??= `${k}[${f}][${i}]: native ${nat[k][f][i]} wasm ${res.params[k][f * w + i]}`;
        }
  return { n, first };
}

test('full default synthesis in a generated room, compared with the native CLI', { skip: noWeights }, async (t) => {
  const dir = mkdtempSync(path.join(os.tmpdir(), 'lm-wasm-'));
  const nativeJson = path.join(dir, 'native.json');
  // the CLI runs in its own process while the wasm synthesizes here
  const native = runCli(['synthesize', ...defaultCliArgs, '--json', '--out', path.join(dir, 'native.glb'), '--motion-json', nativeJson]);

  const room = lm.generateRoom(defaultRoom);
  assert.equal(room.name, 'room 7');
  assert.ok(room.info.seats.length >= 1);
  assert.deepEqual(room.info.room.targets[0].map((v) => Math.round(v * 100) / 100), [0.5, 4.63]);
  const stages = [];
  const res = lm.synthesize(defaultRequest, { onProgress: (s, f) => { stages.push([s, f]); } });

  // shape of the result
  const F = res.frames;
  assert.ok(F > 150 && F < 220, `frames ${F}`);
  assert.equal(res.fps, 30);
  assert.equal(res.params.t.length, F * 3);
  assert.equal(res.params.r.length, F * 6);
  assert.equal(res.params.pose.length, F * 126);
  assert.equal(res.params.hands.length, F * 24);
  assert.equal(res.params.beta.length, 10);
  assert.equal(res.joints.length, F * 55 * 3);
  assert.equal(res.vertices(F - 1).length, lm.body.vertices * 3);
  assert.equal(lm.bodyFaces().length, lm.body.faces * 3);
  assert.equal(res.subgoals[0].frame, 0);
  assert.equal(res.subgoals.at(-1).frame, F - 1);
  assert.equal(res.metrics.segments, res.subgoals.length - 1);
  assert.ok(res.path.length >= 4 && res.path.length % 2 === 0);
  assert.ok(stages.length > 3, 'progress reported');
  for (let i = 1; i < stages.length; ++i) assert.ok(stages[i][1] >= stages[i - 1][1], 'progress is monotonic');
  assert.equal(stages.at(-1)[1], 1);
  // the end is reached: last pelvis near the goal on the floor
  const last = (F - 1) * 55 * 3;
  assert.ok(Math.hypot(res.joints[last] - 2.9, res.joints[last + 2] - 1.0) < 0.3);

  // exports
  const glb = res.toGLB();
  assert.equal(new TextDecoder().decode(glb.subarray(0, 4)), 'glTF');
  assert.equal(new DataView(glb.buffer, glb.byteOffset).getUint32(8, true), glb.length);
  assert.ok(res.toGLB({ scene: false, subgoals: false }).length < glb.length);
  const three = path.join(root, 'web/node_modules/three/examples/jsm/loaders/GLTFLoader.js');
  if (existsSync(three)) { // the GLB plays in three.js: one skinned body (55 bones), the scene, the sub-goal bodies
    const { GLTFLoader } = await import(three);
    const gltf = await new GLTFLoader().parseAsync(glb.buffer.slice(glb.byteOffset, glb.byteOffset + glb.length), '');
    const skinned = [];
    gltf.scene.traverse((o) => { if (o.isSkinnedMesh) skinned.push(o); });
    assert.equal(skinned.length, 1);
    assert.equal(skinned[0].skeleton.bones.length, 55);
    assert.equal(gltf.animations.length, 1);
    assert.ok(Math.abs(gltf.animations[0].duration - (F - 1) / 30) < 1e-3);
  }
  const doc = JSON.parse(res.toJSON());
  assert.equal(doc.format, 'longmotion.motion');
  assert.equal(doc.frames, F);
  assert.deepEqual(doc.subgoal_frames, res.subgoals.map((s) => s.frame));

  // the native CLI on the same request and seed: the same motion bit for bit. Both builds use
  // one summation order for every product (nn_gemm.cpp), no FMA contraction, scalar Eigen and
  // portable_math.h's elementary functions (wasm/README.md, "Same bits"); before that the
  // optimizer's Adam steps amplified last-bit differences to 9.5 mm.
  const summary = JSON.parse(await native);
  const nat = JSON.parse(readFileSync(nativeJson, 'utf8'));
  assert.equal(nat.frames, F, 'same number of frames');
  assert.deepEqual(nat.subgoal_frames, doc.subgoal_frames);
  const pd = paramDiff(nat, res);
  assert.equal(pd.n, 0, `${pd.n} parameters differ from the native CLI's, first ${pd.first} (LONGMOTION_TRACE=1 / create({ trace: true }) name the stage)`);
  const whole = jointDiff(nat, res, range(F));
  t.diagnostic(`max joint difference wasm vs native ${whole.toExponential(2)} m over ${F} frames`);
  assert.ok(whole < 1e-4, `max joint difference wasm vs native ${whole} m`);
  for (const k of ['segments', 'seconds', 'route_length_m', 'goal_err_m', 'non_collision', 'contact', 'penetration_mean',
                   'penetration_max', 'foot_skate_mps', 'jerk_mps3'])
    assert.equal(res.metrics[k], summary[k], `${k}: native ${summary[k]} wasm ${res.metrics[k]}`);
  assert.deepEqual(res.metrics.energy_after, summary.energy_after);
  assert.deepEqual(res.metrics.foot_lock, summary.foot_lock, 'the foot-lock stage ran the same in both');
  assert.ok(res.metrics.foot_lock.contact_runs > 0);

  res.dispose();
  room.dispose();
  { const m = lm.memory(); assert.deepEqual([m.scenes, m.models, m.results], [0, 1, 0]); }
});

test('same request and seed give the native motion bit for bit (networks, no optimizer)', { skip: noWeights }, async (t) => {
  const dir = mkdtempSync(path.join(os.tmpdir(), 'lm-wasm-'));
  const nativeJson = path.join(dir, 'native.json');
  const native = runCli(['synthesize', ...defaultCliArgs, '--no-optimize', '--json', '--out', path.join(dir, 'n.glb'), '--motion-json', nativeJson]);
  const room = lm.generateRoom(defaultRoom);
  const res = room.synthesize({ ...defaultRequest, optimize: false });
  await native;
  const nat = JSON.parse(readFileSync(nativeJson, 'utf8'));
  assert.equal(nat.frames, res.frames);
  const pd = paramDiff(nat, res);
  assert.equal(pd.n, 0, `${pd.n} parameters differ from the native CLI's, first ${pd.first}`);
  const d = jointDiff(nat, res, range(res.frames));
  t.diagnostic(`max joint difference wasm vs native ${d.toExponential(2)} m over ${res.frames} frames`);
  assert.ok(d < 1e-4, `max joint difference wasm vs native ${d} m`);
  res.dispose();
  room.dispose();
});

test('stage checksums (trace) agree with the native CLI stage by stage', { skip: noWeights }, async () => {
  const args = ['synthesize', '--room', String(defaultRoom), '--start', shortRequest.start.join(','), '--end', shortRequest.end.join(','),
                '--seed', String(shortRequest.seed), '--candidates', '1', '--no-optimize', '--json', '--out', '/dev/null'];
  const native = spawnSync(cli, args, { env: { ...process.env, LONGMOTION_TRACE: '1' }, encoding: 'utf8' });
  assert.equal(native.status, 0, native.stderr);
  const nativeLines = native.stderr.split('\n').filter((l) => l.startsWith('trace '));
  const lines = [];
  const write = process.stderr.write;
  process.stderr.write = (s, ...rest) => {
    for (const l of String(s).split('\n')) if (l.startsWith('trace ')) lines.push(l);
    return String(s).startsWith('trace ') ? true : write.call(process.stderr, s, ...rest);
  };
  let traced;
  try {
    traced = await create({ trace: true });
    const room = traced.generateRoom(defaultRoom);
    room.synthesize(shortRequest).dispose();
    room.dispose();
  } finally {
    process.stderr.write = write;
    traced?.dispose();
  }
  const stages = nativeLines.map((l) => l.split(' ')[1]);
  for (const s of ['body.template', 'scene.sdf', 'plan.subgoals', 'subgoals.cvae_samples', 'segments.pred', 'motion.networks'])
    assert.ok(stages.includes(s), `native trace has stage ${s}: ${stages.join(', ')}`);
  // the wasm module builds its body once per instance, the CLI once per run: compare in order
  assert.deepEqual(lines, nativeLines);
});

test('weights from bytes (the browser path) load; bad weights throw', { skip: noWeights }, async () => {
  const [prior, route, pose, cvae, motion] = ['pose_prior', 'route_ours', 'pose_ours', 'cvae_ours', 'motion_db'].map((n) =>
    readFileSync(path.join(modelsDir, `${n}.safetensors`)));
  const wasmBinary = readFileSync(new URL(lm.moduleUrl.replace(/\.mjs$/, '.wasm')));
  const lm2 = await create({ wasmBinary: wasmBinary.buffer.slice(wasmBinary.byteOffset, wasmBinary.byteOffset + wasmBinary.length),
                             weights: { prior, route, pose, cvae, motion }, weightsName: 'test weights' });
  assert.equal(lm2.modelsSource, 'test weights');
  lm2.dispose();
  assert.throws(() => lm2.generateRoom(1), /instance was disposed/);
  await assert.rejects(create({ weights: { prior, route, pose } }), /weights\.cvae is missing/);
  await assert.rejects(create({ weights: { prior, route, pose, cvae: 'x' } }), /weights\.cvae: expected an ArrayBuffer or Uint8Array/);
  await assert.rejects(create({ weights: { prior, route, pose, cvae } }), /weights\.motion is missing/);
  await assert.rejects(create({ weights: { prior: route, route, pose, cvae, motion } }), (e) => e.name === 'LongMotionError' && /pose_prior/.test(e.message));
  await assert.rejects(create({ weights: { prior, route, pose, cvae, motion: cvae } }), (e) => e.name === 'LongMotionError' && /motion_db/.test(e.message));
});

test('a script (sit, walk, sit) gives the same motion as the CLI, as a string and as step objects', { skip: noWeights }, async () => {
  const room = lm.generateRoom(7);
  const script = 'sit@1.35,5.75:1; walk@2.8,3.0; sit@1.46,1.23:1';
  const r = room.synthesize({ start: [3.0, 3.5], steps: script });
  assert.equal(r.metrics.steps.length, 3);
  for (const s of r.metrics.steps) assert.ok(s.success, JSON.stringify(s));
  const objects = [{ action: 'sit', at: [1.35, 5.75], seconds: 1 }, { action: 'walk', to: [2.8, 3.0] }, { action: 'sit', at: [1.46, 1.23], seconds: 1 }];
  const r2 = room.synthesize({ start: [3.0, 3.5], steps: objects });
  assert.equal(r2.frames, r.frames);
  assert.deepEqual(Array.from(r2.params.pose), Array.from(r.params.pose));
  // the native CLI gives the same motion bit for bit
  const dir = mkdtempSync(path.join(os.tmpdir(), 'lm-steps-'));
  const out = path.join(dir, 'motion.json');
  await runCli(['synthesize', '--room', '7', '--start', '3.0,3.5', '--steps', script, '--motion-json', out, '--out', path.join(dir, 'm.glb')]);
  const native = JSON.parse(readFileSync(out, 'utf8'));
  assert.equal(native.frames, r.frames);
  const d = paramDiff(native, r);
  assert.equal(d.n, 0, d.first);
  r.dispose(); r2.dispose(); room.dispose();
});

test('sit on the sofa by the door', { skip: noWeights }, () => {
  const room = lm.generateRoom(defaultRoom);
  const sofa = room.info.seats.find((s) => room.info.objects[s.object].category === 'sofa' && s.center[2] > 5);
  assert.ok(sofa, 'room 7 has the sofa at the far wall');
  const res = room.synthesize({ start: [0.5, 4.63], end: [sofa.center[0], sofa.center[2]], action: 'sit', seed: 2, candidates: 2 });
  assert.equal(res.metrics.action, 'sit');
  assert.equal(typeof res.metrics.sit_success, 'boolean');
  assert.ok(Math.abs(res.sit.seatHeight - sofa.center[1]) < 1e-5);
  // the last pelvis is above the seat, lower than standing
  const pelvis = res.joints.subarray((res.frames - 1) * 165, (res.frames - 1) * 165 + 3);
  assert.ok(pelvis[1] < 0.85, `seated pelvis height ${pelvis[1]}`);
  assert.ok(Math.hypot(pelvis[0] - res.sit.seated[0], pelvis[2] - res.sit.seated[1]) < 0.25);
  res.dispose();
  room.dispose();
});

test('a GLB scene written by the CLI loads and gives the same motion as the generated room', { skip: noWeights }, async () => {
  const dir = mkdtempSync(path.join(os.tmpdir(), 'lm-wasm-'));
  const file = path.join(dir, 'room7.glb');
  await runCli(['inspect', 'scene', '--room', String(defaultRoom), '--parametric', '--out', file]);
  const room = lm.generateRoom(defaultRoom);
  const scene = lm.loadScene(readFileSync(file)); // format from the "glTF" magic
  assert.equal(scene.name, 'scene.glb');
  assert.equal(scene.info.triangles, room.info.triangles);
  assert.deepEqual(scene.info.objects.map((o) => o.name), room.info.objects.map((o) => o.name));
  const q = { ...defaultRequest, optimize: false, candidates: 2 };
  const a = room.synthesize(q), b = scene.synthesize(q);
  assert.equal(a.frames, b.frames);
  let d = 0;
  for (let k = 0; k < a.joints.length; ++k) d = Math.max(d, Math.abs(a.joints[k] - b.joints[k]));
  assert.ok(d < 1e-4, `max joint difference ${d} m`);
  for (const o of [a, b, room, scene]) o.dispose();
});
