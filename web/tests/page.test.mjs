// The web page in headless Chromium (playwright-core from web/node_modules, Debian's
// /usr/bin/chromium): web/serve.mjs started in-process on a free port.
//  1. default request (?autorun: door → sofa, sit) — phase timings and download size (written to
//     out/web/timings.json); then start (dragged for facing) and end set by canvas clicks, a via
//     point, synthesize, frames vs metrics.seconds, pixel variance of a canvas screenshot, GLB and
//     JSON downloads, 'lie' shown as an error; screenshots in out/web/.
//  2. a furniture GLB dropped (DataTransfer on the canvas; written by the CLI), a shared-data bed
//     through the file input (if ../shared/data is there: bed → lie → error), a malformed x.glb,
//     a scene too large for the distance field, an unreachable end, a cancelled synthesis, then
//     generate room + synthesize still works.
// Skipped when Chromium, playwright-core, the weights or the wasm build are missing.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import crypto from 'node:crypto';
import os from 'node:os';
import path from 'node:path';

import { startServer, repoRoot as root } from '../serve.mjs';

const chromium = process.env.CHROMIUM ?? '/usr/bin/chromium';
const playwright = path.join(root, 'web/node_modules/playwright-core/index.mjs');
const cli = process.env.LONGMOTION_CLI ?? path.join(root, 'build/longmotion');
const weights = ['pose_prior', 'route_ours', 'pose_ours', 'cvae_ours', 'motion_db'].map((n) => path.join(root, 'models', `${n}.safetensors`));
const wasm = ['wasm/dist/longmotion.mjs', 'build-wasm/wasm/longmotion.mjs'].some((f) => existsSync(path.join(root, f)));
const skip = (!existsSync(chromium) && `no ${chromium}`) || (!existsSync(playwright) && 'playwright-core is not installed (cd web && npm ci)')
  || (weights.some((f) => !existsSync(f)) && 'weights missing in models/') || (!wasm && 'the wasm module is not built (cmake --build build-wasm)');
const outDir = path.join(root, 'out/web');
const sharedBed = path.resolve(root, '../shared/data/scenes/furniture/kenney/bedDouble.glb');

let server, browser, served = [];
before(async () => {
  if (skip) return;
  mkdirSync(outDir, { recursive: true });
  server = await startServer({ port: 0, onResponse: (r) => served.push(r) });
  const { chromium: pw } = await import(playwright);
  browser = await pw.launch({ executablePath: chromium, args: ['--no-sandbox'] });
});
after(async () => {
  await browser?.close();
  server?.close();
});

const url = (q = '') => `http://127.0.0.1:${server.address().port}/web/${q}`;

async function openPage(q) {
  const p = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const problems = [];
  p.on('pageerror', (e) => problems.push(`pageerror: ${e.message}`));
  p.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
  await p.goto(url(q));
  return { p, problems };
}

const hook = (p, fn, arg) => p.evaluate(fn, arg);
const waitFor = (p, fn, arg, timeout = 60000) => p.waitForFunction(fn, arg, { timeout, polling: 100 });
let tStep = Date.now();
const step = (t, what) => { t.diagnostic(`${((Date.now() - tStep) / 1000).toFixed(2)} s  ${what}`); tStep = Date.now(); };

// Pixel statistics of a PNG screenshot, decoded by the browser: luminance sd, distinct colours.
async function pixelStats(p, png) {
  return p.evaluate(async (b64) => {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const bmp = await createImageBitmap(new Blob([bytes], { type: 'image/png' }));
    const c = new OffscreenCanvas(bmp.width, bmp.height);
    const ctx = c.getContext('2d');
    ctx.drawImage(bmp, 0, 0);
    const d = ctx.getImageData(0, 0, bmp.width, bmp.height).data;
    let s = 0, s2 = 0;
    const colours = new Set();
    const n = d.length / 4;
    for (let i = 0; i < d.length; i += 4) {
      const y = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
      s += y; s2 += y * y;
      if (i % 64 === 0) colours.add((d[i] >> 3) << 10 | (d[i + 1] >> 3) << 5 | (d[i + 2] >> 3));
    }
    const mean = s / n;
    return { width: bmp.width, height: bmp.height, mean, sd: Math.sqrt(Math.max(0, s2 / n - mean * mean)), colours: colours.size };
  }, png.toString('base64'));
}

// A floor point's pixel through the page's camera, checked to hit the floor (not furniture).
async function floorPixel(p, x, z) {
  return hook(p, ([x, z]) => {
    const c = window.longmotionPage.floorToClient(x, z);
    const hit = window.longmotionPage.pickAt(c.x, c.y);
    return { ...c, hit };
  }, [x, z]);
}

async function clickSynthesize(p) {
  const n = await hook(p, () => window.longmotionPage.results + window.longmotionPage.errors + window.longmotionPage.cancelled);
  await p.click('#btn-synth');
  await waitFor(p, (n) => { const s = window.longmotionPage; return s.results + s.errors + s.cancelled > n && s.state === 'idle'; }, n, 90000);
  return hook(p, () => ({ result: window.longmotionPage.lastResult, error: document.getElementById('error').hidden ? null : document.getElementById('error-text').textContent }));
}

function commit() {
  try { return execFileSync('git', ['-C', root, 'rev-parse', '--short', 'HEAD'], { encoding: 'utf8' }).trim(); } catch { return 'unknown'; }
}

test('default request, then start and end by canvas clicks: motion, frames, non-blank canvas, downloads', { skip, timeout: 150000 }, async (t) => {
  served = [];
  tStep = Date.now();
  const t0 = Date.now();
  const { p, problems } = await openPage('?autorun&autoplay=0');
  await waitFor(p, () => window.longmotionPage.lastResult?.drawn || window.longmotionPage.lastError, null, 90000);
  const wallMs = Date.now() - t0;
  const first = await hook(p, () => ({ r: window.longmotionPage.lastResult, t: window.longmotionPage.timings, e: window.longmotionPage.lastError, coi: window.longmotionPage.crossOriginIsolated }));
  assert.equal(first.e, null, `default request failed: ${first.e}`);
  assert.equal(first.coi, true, 'served with COOP/COEP: cross-origin isolated');
  assert.equal(first.r.action, 'sit');
  assert.equal(first.r.metrics.sit_success !== undefined, true);
  // download size of the page up to the first motion (response bodies as served)
  const kinds = { wasm: 0, weights: 0, js: 0, other: 0 };
  for (const r of served) {
    const ext = path.extname(new URL(r.url, 'http://x').pathname);
    kinds[ext === '.wasm' ? 'wasm' : ext === '.safetensors' ? 'weights' : ext === '.js' || ext === '.mjs' ? 'js' : 'other'] += r.bytes;
  }
  const total = Object.values(kinds).reduce((a, b) => a + b, 0);
  const threeBytes = served.filter((r) => r.url.includes('/node_modules/three/')).reduce((a, r) => a + r.bytes, 0);
  const report = {
    date: new Date().toISOString(), commit: commit(), machine: `${os.cpus().length} cores, ${os.cpus()[0]?.model ?? ''}`.trim(),
    page_load_to_first_motion_s: +(first.t.firstFrame.at / 1000).toFixed(2),
    phases_s: {
      wasm_and_weights_load: +(first.t.wasm.at / 1000).toFixed(2), worker_create_seconds: +first.t.wasm.coreSeconds.toFixed(2),
      room_generation: +(first.t.room.ms / 1000).toFixed(2), synthesis: +(first.t.synth.ms / 1000).toFixed(2),
      synthesis_core: +first.t.synth.coreSeconds.toFixed(2), glb_parse: +(first.t.glbLoad.ms / 1000).toFixed(2),
      first_frame_drawn: +(first.t.firstFrame.ms / 1000).toFixed(2),
    },
    test_wall_s: +(wallMs / 1000).toFixed(2),
    download_bytes: { ...kinds, three_js: threeBytes, total, requests: served.length },
    motion: { frames: first.r.frames, seconds: first.r.seconds, timings_s: first.r.metrics.timings_s },
  };
  writeFileSync(path.join(outDir, 'timings.json'), JSON.stringify(report, null, 2) + '\n');
  t.diagnostic(`first motion: ${JSON.stringify(report)}`);
  assert.ok(kinds.wasm > 1e5 && kinds.weights > 1e6 && threeBytes > 5e5, JSON.stringify(kinds));
  await p.waitForTimeout(300);
  await p.screenshot({ path: path.join(outDir, 'default-sit.png') });
  step(t, 'default motion, screenshot');

  // frames agree with the metrics and with the GLB clip
  const r0 = first.r;
  assert.ok(r0.frames > 0);
  assert.ok(Math.abs(r0.frames - (r0.seconds * 30 + 1)) <= 1.01, `frames ${r0.frames} vs seconds ${r0.seconds}`);
  assert.equal(r0.clipFrames, r0.frames);
  assert.ok(r0.subgoalBodies >= 2, 'gray sub-goal bodies in the scene');

  // a new request by clicks: Start (drag toward +x: facing 90°), End, one via point
  const info = await hook(p, () => window.longmotionPage.scene);
  const targets = info.room.targets;
  const s = targets[0];
  await p.click('#mode-start');
  const a = await floorPixel(p, s[0], s[1]);
  const b = await floorPixel(p, s[0] + 0.6, s[1]);
  assert.ok(a.visible && !a.hit.seat && b.visible, JSON.stringify({ a, b }));
  await p.mouse.move(a.x, a.y);
  await p.mouse.down();
  await p.mouse.move((a.x + b.x) / 2, (a.y + b.y) / 2, { steps: 3 });
  await p.mouse.move(b.x, b.y, { steps: 3 });
  await p.mouse.up();
  let rq = await hook(p, () => window.longmotionPage.request);
  assert.ok(Math.hypot(rq.start[0] - s[0], rq.start[1] - s[1]) < 0.05, `start ${rq.start} vs ${s}`);
  assert.ok(Math.abs(rq.start[2] - 90) < 8, `dragging toward +x faces 90°, got ${rq.start[2]}`);
  // end: the reachable target farthest from the start that the camera sees on the floor
  const onFloor = (q) => q.visible && q.hit && q.hit.seat === undefined && q.hit.bed === undefined && (q.hit.category == null || q.hit.category === 'floor');
  const byDistance = targets.slice(1).sort((u, v) => Math.hypot(v[0] - s[0], v[1] - s[1]) - Math.hypot(u[0] - s[0], u[1] - s[1]));
  let e = null, ePix = null;
  for (const c of byDistance) { const q = await floorPixel(p, c[0], c[1]); if (onFloor(q)) { e = c; ePix = q; break; } }
  assert.ok(e, `no visible target among ${JSON.stringify(targets)}`);
  await p.click('#mode-end');
  await p.mouse.click(ePix.x, ePix.y);
  rq = await hook(p, () => window.longmotionPage.request);
  assert.ok(Math.hypot(rq.end[0] - e[0], rq.end[1] - e[1]) < 0.05, `end ${rq.end} vs ${e}`);
  assert.equal(rq.action, 'walk');
  assert.equal(rq.end.length, 2, 'a click without drag sets no facing');
  // a via point (another target, so it is reachable), shift-click
  const v = byDistance.find((c) => c !== e && Math.hypot(c[0] - s[0], c[1] - s[1]) > 0.8 && Math.hypot(c[0] - e[0], c[1] - e[1]) > 0.8);
  if (v) {
    const q = await floorPixel(p, v[0], v[1]);
    if (onFloor(q)) {
      await p.keyboard.down('Shift');
      await p.mouse.click(q.x, q.y);
      await p.keyboard.up('Shift');
      rq = await hook(p, () => window.longmotionPage.request);
      assert.equal(rq.via?.length, 1, JSON.stringify(rq));
    }
  }
  step(t, 'start, end, via by clicks');
  // body shape: stature slider (beta 0) → the label in metres from the rest body, and the request
  const st0 = await hook(p, () => window.longmotionPage.stature);
  assert.ok(Math.abs(st0 - 1.73) < 0.01, `default stature ${st0}`);
  await hook(p, () => { const el = document.getElementById('beta-0'); el.value = '1.5'; el.dispatchEvent(new Event('input')); });
  await waitFor(p, (s) => window.longmotionPage.stature !== s, st0);
  const st1 = await hook(p, () => window.longmotionPage.stature);
  assert.ok(st1 > st0 + 0.05 && st1 < 2.2, `stature at beta0 = 1.5: ${st1}`);
  assert.equal(await p.textContent('#stature-label'), `${st1.toFixed(2)} m`);
  rq = await hook(p, () => window.longmotionPage.request);
  assert.equal(rq.beta[0], 1.5);
  const out = await clickSynthesize(p);
  step(t, 'synthesized the clicked request');
  assert.equal(out.error, null, `clicked request failed: ${out.error} (${JSON.stringify(rq)})`);
  const r = out.result;
  assert.equal(r.action, 'walk');
  assert.deepEqual(r.request.start, rq.start);
  assert.equal(r.request.beta[0], 1.5);
  assert.ok(r.frames > 0 && r.frames === r.metrics.frames);
  assert.ok(Math.abs(r.frames - (r.seconds * 30 + 1)) <= 1.01, `frames ${r.frames} vs seconds ${r.seconds}`);
  assert.equal(r.clipFrames, r.frames);
  assert.ok(r.metrics.goal_err_m < 0.3, `goal error ${r.metrics.goal_err_m} m`);
  await waitFor(p, () => window.longmotionPage.lastResult.drawn);
  // play advances the time; pause stops it
  await p.click('#btn-play');
  await p.waitForTimeout(400);
  await p.click('#btn-play');
  const pb = await hook(p, () => window.longmotionPage.playback());
  assert.ok(!pb.playing && pb.time > 0, JSON.stringify(pb));
  // the animated body follows the result: its pelvis bone at the first, middle and last frame
  for (const f of [0, Math.floor(r.frames / 2), r.frames - 1]) {
    const d = await hook(p, (f) => {
      const el = document.getElementById('scrub'); el.value = String(f); el.dispatchEvent(new Event('input'));
      const a = window.longmotionPage.bonePosition('pelvis'), b = window.longmotionPage.pelvisAt(f);
      return { a, b, frame: window.longmotionPage.playback().frame };
    }, f);
    assert.equal(d.frame, f);
    assert.ok(d.a && Math.hypot(d.a[0] - d.b[0], d.a[1] - d.b[1], d.a[2] - d.b[2]) < 0.02, `frame ${f}: pelvis bone ${d.a} vs joint ${d.b}`);
  }
  // scrub to the middle and look at the canvas
  await hook(p, (f) => { const el = document.getElementById('scrub'); el.value = String(f); el.dispatchEvent(new Event('input')); }, Math.floor(r.frames / 2));
  assert.equal((await hook(p, () => window.longmotionPage.playback())).frame, Math.floor(r.frames / 2));
  await p.waitForTimeout(200);
  const png = await p.locator('#view canvas').screenshot({ path: path.join(outDir, 'clicked-walk.png') });
  const st = await pixelStats(p, png);
  t.diagnostic(`canvas pixels: ${JSON.stringify(st)}`);
  assert.ok(st.sd > 12 && st.colours > 50, `the canvas looks blank: ${JSON.stringify(st)}`);
  await p.screenshot({ path: path.join(outDir, 'clicked-walk-page.png') });
  step(t, 'screenshots, pixel check');

  // downloads: the GLB (with the scene) and the motion JSON
  const [glbDl] = await Promise.all([p.waitForEvent('download'), p.click('#btn-glb')]);
  const glb = readFileSync(await glbDl.path());
  assert.equal(glbDl.suggestedFilename(), 'motion.glb');
  assert.equal(glb.subarray(0, 4).toString(), 'glTF');
  assert.equal(glb.readUInt32LE(8), glb.length);
  assert.ok(glb.length > r.glbBytes, 'the download includes the scene');
  const [jsonDl] = await Promise.all([p.waitForEvent('download'), p.click('#btn-json')]);
  const doc = JSON.parse(readFileSync(await jsonDl.path(), 'utf8'));
  assert.equal(doc.format, 'longmotion.motion');
  step(t, 'downloads');

  // 'lie' is answered with a clear error in the page, which stays usable
  await p.selectOption('#action', 'lie');
  const lie = await clickSynthesize(p);
  assert.match(lie.error ?? '', /lie/);
  await p.screenshot({ path: path.join(outDir, 'error-lie.png') });
  step(t, "'lie' error");
  await p.selectOption('#action', 'walk');
  assert.deepEqual(problems, []);
  await p.close();
});

test('dropped furniture GLB, a bed, a malformed file, an unreachable goal, cancel: errors in the page, which stays usable', { skip, timeout: 150000 }, async (t) => {
  tStep = Date.now();
  const { p, problems } = await openPage('?autoplay=0');
  await waitFor(p, () => window.longmotionPage.ready || window.longmotionPage.lastError, null, 90000);
  assert.equal(await hook(p, () => window.longmotionPage.lastError), null);
  step(t, 'page ready');
  const scenes = () => hook(p, () => window.longmotionPage.scenes);
  const errors = () => hook(p, () => window.longmotionPage.errors);
  const bannerText = () => hook(p, () => (document.getElementById('error').hidden ? null : document.getElementById('error-text').textContent));

  // 1. a GLB written by our CLI (room 3, one mesh per object), dropped on the canvas
  if (existsSync(cli)) {
    const dir = mkdtempSync(path.join(os.tmpdir(), 'lm-web-'));
    const file = path.join(dir, 'room3.glb');
    const summary = JSON.parse(execFileSync(cli, ['inspect', 'scene', '--room', '3', '--parametric', '--out', file, '--json'], { encoding: 'utf8' }));
    const n = await scenes();
    await hook(p, ([b64, name]) => {
      const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
      const dt = new DataTransfer();
      dt.items.add(new File([bytes], name, { type: 'model/gltf-binary' }));
      const canvas = document.querySelector('#view canvas');
      for (const type of ['dragenter', 'dragover', 'drop']) canvas.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true, cancelable: true }));
    }, [readFileSync(file).toString('base64'), 'room3.glb']);
    await waitFor(p, (n) => window.longmotionPage.scenes > n || window.longmotionPage.lastError, n);
    const sc = await hook(p, () => window.longmotionPage.scene);
    assert.equal(await bannerText(), null);
    assert.equal(sc.name, 'room3.glb');
    assert.equal(sc.objects, summary.object_count);
    assert.equal(sc.triangles, summary.triangles);
    assert.equal(sc.seats, summary.seats.length);
    const text = await p.textContent('#scene-info');
    assert.ok(text.includes(`${summary.object_count} objects, ${summary.triangles} triangles`), text);
    assert.equal(await hook(p, () => window.longmotionPage.request), null, 'a new scene clears the request');
    await p.screenshot({ path: path.join(outDir, 'dropped-glb.png') });
    step(t, 'dropped a CLI-written GLB');
  }

  // 2. a furniture GLB from the shared data (a Kenney bed, scale 0.69) through the file input;
  //    clicking the bed asks for 'lie', which these weights answer with a clear error
  if (existsSync(sharedBed)) {
    await p.fill('#scale', '0.69');
    const n = await scenes();
    await p.setInputFiles('#file-input', sharedBed);
    await waitFor(p, (n) => window.longmotionPage.scenes > n || window.longmotionPage.lastError, n);
    const sc = await hook(p, () => window.longmotionPage.scene);
    assert.equal(await bannerText(), null);
    assert.equal(sc.name, 'bedDouble.glb');
    assert.ok(sc.triangles > 0 && sc.objects >= 1);
    if (sc.beds > 0) {
      const c = sc;
      const b = await hook(p, () => window.longmotionPage.affordances().beds[0]);
      await p.click('#mode-end');
      const q = await hook(p, (b) => { const c = window.longmotionPage.floorToClient(b.center[0], b.center[2], b.center[1] + 0.012); return { ...c, hit: window.longmotionPage.pickAt(c.x, c.y) }; }, b);
      assert.equal(q.hit?.bed, 0, JSON.stringify(q));
      await p.mouse.click(q.x, q.y);
      const rq = await hook(p, () => window.longmotionPage.request);
      assert.equal(await p.inputValue('#action'), 'lie');
      assert.equal(rq, null, 'no start yet');
      // start: on the floor beside the bed
      await p.click('#mode-start');
      const s = await floorPixel(p, c.boundsMax[0] + 0.7, (c.boundsMin[2] + c.boundsMax[2]) / 2);
      await p.mouse.click(s.x, s.y);
      const out = await clickSynthesize(p);
      assert.match(out.error ?? '', /lie/);
      await p.screenshot({ path: path.join(outDir, 'bed-lie-error.png') });
    }
    await p.fill('#scale', '1');
    step(t, 'shared-data bed: lie → error');
  }

  // 3. a malformed file: random bytes named x.glb → an error in the page, the scene stays
  const before = await hook(p, () => window.longmotionPage.scene?.name ?? null);
  const nErr = await errors();
  await p.setInputFiles('#file-input', { name: 'x.glb', mimeType: 'model/gltf-binary', buffer: crypto.createHash('sha512').update('x').digest() });
  await waitFor(p, (n) => window.longmotionPage.errors > n, nErr);
  const bad = await bannerText();
  assert.match(bad ?? '', /x\.glb/);
  assert.equal(await hook(p, () => window.longmotionPage.state), 'idle');
  assert.equal(await hook(p, () => window.longmotionPage.scene?.name ?? null), before, 'the previous scene stays');
  await p.screenshot({ path: path.join(outDir, 'error-malformed.png') });
  t.diagnostic(`malformed file: ${bad}`);
  step(t, 'malformed file');
  // a scene too large for the distance field (a 900 m floor) → the core's clear error
  const nErr2 = await errors();
  const huge = 'v 0 0 0\nv 900 0 0\nv 900 0 900\nv 0 0 900\nv 1 0 1\nv 2 0 1\nv 1 1 2\nf 1 2 3\nf 1 3 4\nf 5 6 7\n';
  await p.setInputFiles('#file-input', { name: 'huge.obj', mimeType: 'text/plain', buffer: Buffer.from(huge) });
  await waitFor(p, (n) => window.longmotionPage.errors > n, nErr2);
  const tooLarge = await bannerText();
  assert.match(tooLarge ?? '', /^huge\.obj: .*exceeds/);
  assert.equal(await hook(p, () => window.longmotionPage.scene?.name ?? null), before, 'the previous scene stays');
  t.diagnostic(`scene too large: ${tooLarge}`);
  step(t, 'scene too large');

  // 4. generate room 7 again: the default request is prefilled
  let n = await scenes();
  await p.fill('#room-seed', '7');
  await p.click('#btn-room');
  await waitFor(p, (n) => window.longmotionPage.scenes > n && window.longmotionPage.state === 'idle', n);
  assert.equal(await bannerText(), null, 'a new action clears the banner');
  const info = await hook(p, () => window.longmotionPage.scene);
  assert.equal(info.name, 'room 7');
  assert.equal((await hook(p, () => window.longmotionPage.request)).action, 'sit');
  step(t, 'generated room 7');

  // 4b. a script typed into the Options: sit on the sofa by the far wall for a second, stand up, walk on
  await p.click('#options summary');
  await p.fill('#steps', 'sit@1.35,5.75:1; walk@2.8,3.0');
  const script = await clickSynthesize(p);
  assert.equal(script.error, null, script.error);
  assert.equal(script.result.metrics.steps.length, 2, JSON.stringify(script.result.metrics.steps));
  for (const st of script.result.metrics.steps) assert.ok(st.success, JSON.stringify(st));
  assert.match(await p.textContent('#status'), /a script of 2 steps/);
  await p.fill('#steps', '');
  await p.click('#options summary');
  step(t, 'a script from the Options');

  // 5. an unreachable end (outside the room) → the planner's error
  await p.click('#mode-end');
  let q = await floorPixel(p, info.boundsMax[0] + 1.2, (info.boundsMin[2] + info.boundsMax[2]) / 2);
  if (!q.visible) q = await floorPixel(p, info.boundsMin[0] - 1.2, (info.boundsMin[2] + info.boundsMax[2]) / 2);
  assert.ok(q.visible, 'a floor point outside the room is on screen');
  await p.mouse.click(q.x, q.y);
  const unreachable = await clickSynthesize(p);
  assert.match(unreachable.error ?? '', /walkable|reach/);
  t.diagnostic(`unreachable end: ${unreachable.error}`);
  step(t, 'unreachable end');

  // 6. the sofa again (click the seat), synthesize and cancel during the optimization
  const seats = await hook(p, () => window.longmotionPage.affordances().seats);
  await p.click('#mode-end');
  q = await hook(p, (b) => { const c = window.longmotionPage.floorToClient(b.center[0], b.center[2], b.center[1] + 0.012); return { ...c, hit: window.longmotionPage.pickAt(c.x, c.y) }; }, seats[0]);
  assert.equal(q.hit?.seat, 0, JSON.stringify(q));
  await p.mouse.click(q.x, q.y);
  assert.equal(await p.inputValue('#action'), 'sit');
  const nCancel = await hook(p, () => window.longmotionPage.cancelled);
  await p.click('#btn-synth');
  await waitFor(p, () => /optimize/.test(document.getElementById('progress-label').textContent), null, 60000);
  // the page stays responsive while the worker computes: round trips and a progress fraction
  const rt = Date.now();
  const prog = await hook(p, () => ({ v: document.getElementById('progress').value, state: window.longmotionPage.state }));
  const rtMs = Date.now() - rt;
  assert.equal(prog.state, 'synthesizing');
  assert.ok(prog.v > 0 && prog.v < 1, JSON.stringify(prog));
  assert.ok(rtMs < 2000, `main thread round trip during synthesis: ${rtMs} ms`);
  t.diagnostic(`main-thread round trip during synthesis: ${rtMs} ms, progress ${prog.v.toFixed(2)}`);
  await p.click('#btn-cancel');
  await waitFor(p, (n) => window.longmotionPage.cancelled > n && window.longmotionPage.state === 'idle', nCancel, 30000);
  assert.equal(await bannerText(), null, 'cancelling is not an error');
  assert.match(await p.textContent('#status'), /Cancelled/);
  step(t, 'cancelled a synthesis');

  // 7. the page still works: a quick synthesis (2 candidates, no optimizer)
  await p.click('#options summary');
  await p.fill('#candidates', '2');
  await p.uncheck('#optimize');
  const ok = await clickSynthesize(p);
  assert.equal(ok.error, null);
  assert.ok(ok.result.frames > 0 && ok.result.action === 'sit');
  assert.equal(ok.result.request.candidates, 2);
  assert.equal(ok.result.request.optimize, false);
  await p.waitForTimeout(200);
  await p.screenshot({ path: path.join(outDir, 'after-errors.png') });
  step(t, 'synthesized after the errors');
  assert.deepEqual(problems, []);
  await p.close();
});
