// GLB files written by the CLI load in three.js (GLTFLoader.parse, in Node: no DOM needed for
// an embedded-buffer GLB without textures): a SkinnedMesh per body with 55 bones and a clip.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, mkdtempSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import os from 'node:os';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const cli = process.env.LONGMOTION_CLI ?? path.join(root, 'build/longmotion');
const three = path.join(root, 'web/node_modules/three');

test('sample-poses GLB loads in three.js with skinned bodies and an animation', async () => {
  const { GLTFLoader } = await import(path.join(three, 'examples/jsm/loaders/GLTFLoader.js'));
  const dir = mkdtempSync(path.join(os.tmpdir(), 'lm-three-'));
  const out = path.join(dir, 'body.glb');
  execFileSync(cli, ['inspect', 'poses', '--out', out]);
  const bytes = readFileSync(out);
  const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const gltf = await new GLTFLoader().parseAsync(ab, '');
  const skinned = [];
  gltf.scene.traverse((o) => { if (o.isSkinnedMesh) skinned.push(o); });
  assert.equal(skinned.length, 6);
  for (const m of skinned) {
    assert.equal(m.skeleton.bones.length, 55);
    assert.ok(m.skeleton.bones[0].name.endsWith('pelvis'), m.skeleton.bones[0].name);
    const w = m.geometry.attributes.skinWeight;
    for (let i = 0; i < w.count; i += 97) {
      const s = w.getX(i) + w.getY(i) + w.getZ(i) + w.getW(i);
      assert.ok(Math.abs(s - 1) < 1e-3);
    }
  }
  assert.equal(gltf.animations.length, 1);
  const clip = gltf.animations[0];
  assert.ok(Math.abs(clip.duration - 149 / 30) < 1e-3, `duration ${clip.duration}`);
  assert.ok(clip.tracks.some((t) => t.name.endsWith('.quaternion')));
  assert.ok(clip.tracks.some((t) => t.name.endsWith('.position')));
});
