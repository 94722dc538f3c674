// Malformed scenes and requests throw LongMotionError with clear messages (the CLI's, where the
// CLI can express the same input), the instance stays usable, and repeated synthesize/dispose
// does not grow the WebAssembly heap without bound.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFile } from 'node:child_process';

import { create, LongMotionError } from '../index.mjs';
import { cli, modelsDir, noWeights, shortRequest } from './common.mjs';

let lm, room;
before(async () => {
  if (noWeights) return;
  lm = await create();
  room = lm.generateRoom(7);
});
after(() => lm && lm.dispose());

function cliError(args) {
  return new Promise((resolve) => {
    execFile(cli, args, { env: { ...process.env, LONGMOTION_MODELS: modelsDir } }, (err, stdout, stderr) => {
      assert.ok(err, 'the CLI fails');
      resolve(stderr.trim().split('\n').at(-1));
    });
  });
}

const boxObj = ['o floor', 'v -200 -200 0', 'v 200 -200 0', 'v 200 200 0', 'v -200 200 0', 'f 1 2 3', 'f 1 3 4',
  'o box', 'v 50 50 0', 'v 90 50 0', 'v 90 90 0', 'v 50 90 0', 'v 50 50 60', 'v 90 50 60', 'v 90 90 60', 'v 50 90 60',
  'f 5 6 7 8', 'f 9 12 11 10', 'f 5 9 10 6', 'f 6 10 11 7', 'f 7 11 12 8', 'f 8 12 9 5'].join('\n');

const clearError = (re) => (e) => {
  assert.ok(e instanceof LongMotionError, `LongMotionError, got ${e && e.constructor && e.constructor.name}: ${e && e.message}`);
  assert.match(e.message, re);
  return true;
};

test('malformed scenes throw and the instance stays usable', { skip: noWeights }, () => {
  const enc = new TextEncoder();
  assert.throws(() => lm.loadScene(new Uint8Array([0x67, 0x6c, 0x54, 0x46, 2, 0, 0, 0, 99, 0, 0, 0])), clearError(/^scene\.glb: /));
  assert.throws(() => lm.loadScene(new Uint8Array(0), { format: 'obj' }), clearError(/^scene\.obj: empty file$/));
  assert.throws(() => lm.loadScene(enc.encode('v 0 0 0\nv 1 0 0\nf 1 2 7\n'), { format: 'obj', name: 'bad.obj' }), clearError(/^bad\.obj: .*(index|range)/i));
  assert.throws(() => lm.loadScene(enc.encode('ply\nformat ascii 1.0\nelement vertex 3\nend_header\n0 0\n'), { format: 'ply' }), clearError(/^scene\.ply: /));
  assert.throws(() => lm.loadScene(enc.encode('{"asset":{"version":"2.0"}}'), { format: 'gltf' }), clearError(/^scene\.gltf: /));
  assert.throws(() => lm.loadScene(enc.encode('x'), { format: 'fbx' }), clearError(/format must be 'glb', 'gltf', 'obj' or 'ply', got 'fbx'/));
  assert.throws(() => lm.loadScene(enc.encode('x')), clearError(/options\.format is required/));
  assert.throws(() => lm.loadScene('v 0 0 0', { format: 'obj' }), clearError(/bytes: expected an ArrayBuffer or Uint8Array, got string/));
  assert.throws(() => lm.loadScene(enc.encode('x'), { format: 'obj', up: 'x' }), clearError(/up must be 'y' or 'z', got 'x'/));
  assert.throws(() => lm.loadScene(enc.encode('x'), { format: 'obj', scale: NaN }), clearError(/scale must be a number .* got NaN/));
  assert.throws(() => lm.generateRoom(-1), clearError(/seed must be an integer/));
  assert.throws(() => lm.generateRoom(1.5), clearError(/seed must be an integer/));
  // a good OBJ still loads after the failures: a 4 m floor and a box (z up, centimetres)
  const s = lm.loadScene(enc.encode(boxObj), { format: 'obj', up: 'z', scale: 0.01, name: 'box_room' });
  assert.equal(s.name, 'box_room.obj');
  assert.equal(s.info.objects.length, 2);
  assert.ok(Math.abs(s.info.boundsMax[1] - 0.6) < 1e-5, `box height ${s.info.boundsMax[1]}`);
  const mesh = s.mesh();
  assert.equal(mesh.indices.length, s.info.triangles * 3);
  s.dispose();
  assert.throws(() => s.mesh(), clearError(/was disposed/));
});

test('malformed requests throw with clear messages; planner errors match the CLI', { skip: noWeights }, async () => {
  const bad = [
    [undefined, /request: must be an object/],
    [{ end: [1, 1] }, /request: start \[x, z, headingDeg\?\] is required/],
    [{ start: [1, 1] }, /request: end .* is required/],
    [{ start: [NaN, 1], end: [1, 1] }, /request: start x must be a finite number, got NaN/],
    [{ start: [1, '2'], end: [1, 1] }, /request: start z must be a finite number, got string/],
    [{ start: [1], end: [1, 1] }, /request: start must have 2 or 3 numbers/],
    [{ start: [1, 1], end: [1e9, 1] }, /request: end x = 1000000000 is out of range/],
    [{ start: [1, 1], end: [1, 1], via: [[1, 2, 3]] }, /request: via\[0\] must have 2 numbers/],
    [{ start: [1, 1], end: [1, 1], action: 'run' }, /request: action must be 'walk', 'sit' or 'lie', got 'run'/],
    [{ start: [1, 1], end: [1, 1], beta: [0, 0] }, /request: beta must have 10 numbers, got 2/],
    [{ start: [1, 1], end: [1, 1], beta: new Array(10).fill(9) }, /request: beta\[0\] = 9 is out of range/],
    [{ start: [1, 1], end: [1, 1], seed: -3 }, /request: seed must be an integer/],
    [{ start: [1, 1], end: [1, 1], candidates: 0 }, /request: candidates must be an integer in 1\.\.64/],
    [{ start: [1, 1], end: [1, 1], optimize: 'no' }, /request: optimize must be a boolean/],
    [{ start: [1, 1], end: [1, 1], footLock: 1 }, /request: footLock must be a boolean/],
    [{ start: [1, 1], end: [1, 1], snap: 5 }, /request: snap must be a number of metres in \[0, 2\]/],
    [{ start: [1, 1], end: [1, 1], stat: [0, 0] }, /request: unknown field 'stat'/],
    [{ start: [1, 1], end: [1, 1], locomotion: 'fly' }, /request: locomotion must be 'matching' or 'networks', got 'fly'/],
    [{ start: [1, 1], steps: [] }, /request: steps must be a non-empty array/],
    [{ start: [1, 1], steps: [{ action: 'sit' }] }, /request: steps\[0\] needs at/],
    [{ start: [1, 1], steps: [{ action: 'sit', at: [1, 2], seconds: 99 }] }, /request: steps\[0\]\.seconds must be a number in \[0, 60\]/],
  ];
  for (const [q, re] of bad) assert.throws(() => lm.synthesize(q), clearError(re), JSON.stringify(q));
  assert.throws(() => lm.synthesize(shortRequest, { onProgress: 3 }), clearError(/onProgress must be a function/));

  // errors from the C++ core carry the CLI's message (stderr minus "longmotion: error: "); strict
  // points (snap 0): with the default snap, (1, 1) and (2.9, 1) move onto the walkable area
  // the step grammar of the CLI, parsed by the core (the CLI names it --steps)
  assert.throws(() => room.synthesize({ start: [3, 3.5], steps: 'walk@2,2; jump@1,2' }),
                clearError(/^request: steps: step 2 'jump@1,2': unknown kind 'jump' \(walk, sit or lie\)$/));
  for (const [q, args] of [
    [{ start: [3, 3.5], steps: [{ action: 'lie', at: [1.35, 5.75] }] }, ['--start', '3,3.5', '--steps', 'lie@1.35,5.75']],
    [{ start: [1, 1], end: [2.9, 1.0], snap: 0 }, ['--start', '1,1', '--end', '2.9,1.0', '--snap', '0']],
    [{ start: [0.5, 4.63], end: [3, 3], action: 'sit' }, ['--start', '0.5,4.63', '--end', '3,3', '--action', 'sit']],
    [{ start: [0.5, 4.63], end: [2.9, 1.0], via: [[1, 1]], snap: 0 }, ['--start', '0.5,4.63', '--end', '2.9,1.0', '--via', '1,1', '--snap', '0']],
  ]) {
    let msg = null;
    try { room.synthesize(q); } catch (e) { assert.ok(e instanceof LongMotionError); msg = e.message; }
    assert.ok(msg, `${JSON.stringify(q)} fails`);
    const native = await cliError(['synthesize', '--room', '7', ...args, '--json', '--out', '/dev/null']);
    assert.equal(`longmotion: error: ${msg}`, native);
  }

  // cancellation from the progress callback, and a throwing callback, unwind cleanly
  assert.throws(() => room.synthesize(shortRequest, { onProgress: () => false }), clearError(/^synthesize: cancelled$/));
  const boom = new RangeError('boom');
  assert.throws(() => room.synthesize(shortRequest, { onProgress: () => { throw boom; } }), (e) => e === boom);
  const other = lm.generateRoom(3);
  other.dispose();
  assert.throws(() => lm.synthesize({ ...shortRequest, scene: other }), clearError(/scene 'room 3' was disposed/));
  assert.throws(() => lm.synthesize(shortRequest), clearError(/no scene/));

  // still usable
  const res = room.synthesize(shortRequest);
  assert.ok(res.frames > 30);
  assert.throws(() => res.vertices(res.frames), clearError(/frame must be an integer in 0\.\./));
  assert.throws(() => res.vertices(0.5), clearError(/frame must be an integer/));
  res.dispose();
  assert.throws(() => res.toGLB(), clearError(/result was disposed/));
  { const m = lm.memory(); assert.deepEqual([m.scenes, m.models, m.results], [1, 1, 0]); }
});

test('repeated synthesize/dispose does not grow memory', { skip: noWeights }, () => {
  const obj = new TextEncoder().encode(boxObj);
  const once = () => {
    const res = room.synthesize(shortRequest);
    assert.equal(res.joints.length, res.frames * 165);
    res.vertices(0);
    res.toGLB();
    res.toJSON();
    res.dispose();
    try { room.synthesize({ start: [1, 1], end: [2, 2], snap: 0 }); } catch { /* an error path too */ }
    let calls = 0;
    try { room.synthesize(shortRequest, { onProgress: () => ++calls < 3 }); } catch { /* cancelled mid-way */ }
    lm.loadScene(obj, { format: 'obj', up: 'z', scale: 0.01 }).dispose();
    try { lm.loadScene(obj.subarray(0, 40), { format: 'obj' }); } catch { /* truncated */ }
  };
  for (let i = 0; i < 2; ++i) once(); // warm-up: the heap reaches its working size
  const m0 = lm.memory();
  const n = 8;
  for (let i = 0; i < n; ++i) once();
  const m1 = lm.memory();
  assert.ok(m1.heapBytes - m0.heapBytes <= 1 << 20, `heap grew from ${m0.heapBytes} to ${m1.heapBytes} bytes over ${n} rounds`);
  assert.ok(Math.abs(m1.allocatedBytes - m0.allocatedBytes) <= 4096, `malloc'd bytes went from ${m0.allocatedBytes} to ${m1.allocatedBytes} over ${n} rounds`);
  assert.deepEqual([m1.results, m1.scenes, m1.models], [0, 1, 1]);
});
