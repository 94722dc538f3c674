// The same package in a browser: headless Chromium (playwright-core from web/node_modules) loads
// wasm/index.mjs inside a module Web Worker, which fetches longmotion.wasm and the weights over
// HTTP, generates a room, synthesizes a short request with progress messages and returns GLB
// bytes. Skipped when Chromium or playwright-core is not installed.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createServer } from 'node:http';
import { existsSync, readFileSync, statSync } from 'node:fs';
import path from 'node:path';

import { root, modelsDir, noWeights, shortRequest } from './common.mjs';

const chromium = process.env.CHROMIUM ?? '/usr/bin/chromium';
const playwright = path.join(root, 'web/node_modules/playwright-core/index.mjs');
const skip = noWeights || (!existsSync(chromium) && `no ${chromium}`) || (!existsSync(playwright) && 'playwright-core is not installed (cd web && npm ci)');

const mime = { '.mjs': 'text/javascript', '.js': 'text/javascript', '.wasm': 'application/wasm', '.html': 'text/html', '.safetensors': 'application/octet-stream' };

const page = `<!doctype html><html><head><meta charset="utf-8"><link rel="icon" href="data:,"></head><body><script type="module">
const w = new Worker('/__test/worker.mjs', { type: 'module' });
window.result = new Promise((resolve) => {
  const progress = [];
  w.onmessage = (e) => { if (e.data.progress) progress.push(e.data.progress); else resolve({ ...e.data, progress }); };
  w.onerror = (e) => resolve({ error: 'worker error: ' + e.message });
});
</script></body></html>`;

const worker = `import { create } from '/wasm/index.mjs';
try {
  const lm = await create();
  const room = lm.generateRoom(7);
  const res = lm.synthesize(${JSON.stringify(shortRequest)}, { onProgress: (s, f) => postMessage({ progress: [s, f] }) });
  const glb = res.toGLB();
  let error = null;
  try { lm.synthesize({ start: [NaN, 0], end: [1, 1] }); } catch (e) { error = e.name + ': ' + e.message; }
  postMessage({ frames: res.frames, joints: res.joints.length, glbMagic: String.fromCharCode(...glb.subarray(0, 4)), glbBytes: glb.length,
                error, moduleUrl: lm.moduleUrl, simd: WebAssembly.validate(new Uint8Array([0,97,115,109,1,0,0,0,1,5,1,96,0,1,123,3,2,1,0,10,10,1,8,0,65,0,253,15,253,98,11])) });
  res.dispose(); room.dispose(); lm.dispose();
} catch (e) { postMessage({ error: 'failed: ' + (e && e.stack || e) }); }
`;

function serve() {
  const server = createServer((req, res) => {
    const url = new URL(req.url, 'http://x');
    const send = (code, type, body) => { res.writeHead(code, { 'content-type': type }); res.end(body); };
    if (url.pathname === '/__test/index.html') return send(200, 'text/html', page);
    if (url.pathname === '/__test/worker.mjs') return send(200, 'text/javascript', worker);
    let file = url.pathname.startsWith('/models/') ? path.join(modelsDir, url.pathname.slice(8)) : path.join(root, url.pathname);
    file = path.normalize(decodeURIComponent(file));
    if (!file.startsWith(root) && !file.startsWith(path.normalize(modelsDir))) return send(403, 'text/plain', 'forbidden');
    if (!existsSync(file) || !statSync(file).isFile()) return send(404, 'text/plain', 'not found');
    send(200, mime[path.extname(file)] ?? 'application/octet-stream', readFileSync(file));
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

test('the package runs in a module Web Worker in Chromium', { skip, timeout: 90000 }, async () => {
  const { chromium: pw } = await import(playwright);
  const server = await serve();
  const browser = await pw.launch({ executablePath: chromium, args: ['--no-sandbox'] });
  try {
    const p = await browser.newPage();
    const errors = [];
    p.on('pageerror', (e) => errors.push(e.message));
    await p.goto(`http://127.0.0.1:${server.address().port}/__test/index.html`);
    const r = await p.evaluate(() => window.result);
    assert.equal(r.error && r.error.startsWith('failed'), false, r.error);
    assert.ok(r.frames > 30, JSON.stringify(r));
    assert.equal(r.joints, r.frames * 165);
    assert.equal(r.glbMagic, 'glTF');
    assert.match(r.error, /^LongMotionError: request: start x must be a finite number, got NaN$/);
    assert.ok(r.progress.length > 2 && r.progress.at(-1)[1] === 1, JSON.stringify(r.progress));
    assert.equal(r.simd, true);
    assert.deepEqual(errors, []);
  } finally {
    await browser.close();
    server.close();
  }
});
