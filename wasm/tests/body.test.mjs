// The WebAssembly build computes the same body as the native CLI.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const wasmDir = process.env.LONGMOTION_WASM_DIR ?? path.join(root, 'build-wasm/wasm');
const cli = process.env.LONGMOTION_CLI ?? path.join(root, 'build/longmotion');

async function load() {
  const { default: create } = await import(path.join(wasmDir, 'longmotion.mjs'));
  return create({ wasmBinary: readFileSync(path.join(wasmDir, 'longmotion.wasm')) });
}

test('wasm body matches the native CLI', async () => {
  const m = await load();
  const info = m.bodyInfo();
  const native = JSON.parse(execFileSync(cli, ['inspect', 'body', '--json'], { encoding: 'utf8' }));
  assert.equal(info.joints, 55);
  assert.equal(info.vertices, native.vertices);
  assert.equal(info.faces, native.faces);
  assert.equal(info.closed, true);
  assert.ok(Math.abs(info.stature_m - native.stature_m) < 1e-4, `${info.stature_m} vs ${native.stature_m}`);
});

test('wasm poses the body and rejects bad parameters without aborting', async () => {
  const m = await load();
  const p = new Float32Array(169);
  // identity rotations in the 6D layout (R00, R01, R10, R11, R20, R21) = (1, 0, 0, 1, 0, 0)
  for (let j = 0; j < 22; ++j) { p[3 + 6 * j] = 1; p[3 + 6 * j + 3] = 1; }
  p[0] = 1.5; // t.x
  const out = m.poseBody(p);
  assert.equal(out.vertices.length, m.bodyInfo().vertices * 3);
  assert.equal(out.joints.length, 55 * 3);
  // rest pose: pelvis at 0.95 m, shifted by t
  assert.ok(Math.abs(out.joints[0] - 1.5) < 1e-4);
  assert.ok(Math.abs(out.joints[1] - 0.95) < 1e-3);
  const bad = m.poseBody(new Float32Array(5));
  assert.match(bad.error, /169 values/);
  p[7] = NaN;
  assert.match(m.poseBody(p).error, /NaN/);
  // still usable after the errors
  p[7] = 0;
  assert.equal(m.poseBody(p).joints.length, 165);
});

test('one version: the CLI, the WebAssembly module, the npm package and CMake agree', async () => {
  const m = await load();
  const cliVersion = execFileSync(cli, ['--version'], { encoding: 'utf8' }).trim();
  const pkg = JSON.parse(readFileSync(path.join(root, 'wasm/package.json'), 'utf8'));
  const cmake = /project\(longmotion VERSION ([0-9.]+)/.exec(readFileSync(path.join(root, 'CMakeLists.txt'), 'utf8'))[1];
  assert.equal(m.version, cliVersion);
  assert.equal(pkg.version, cliVersion);
  assert.equal(cmake, cliVersion);
  assert.match(readFileSync(path.join(root, 'CHANGELOG.md'), 'utf8'), new RegExp(`^## ${cliVersion.replace(/\./g, '\\.')} `, 'm'));
});
