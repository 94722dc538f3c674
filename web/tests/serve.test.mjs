// web/serve.mjs: MIME types, the / redirect, only the page's folders served, path traversal refused,
// COOP/COEP headers (cross-origin isolation for the page's cancel flag).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { request } from 'node:http';

import { startServer, resolvePath, repoRoot } from '../serve.mjs';

function get(port, rawPath) {
  return new Promise((resolve, reject) => {
    // raw path: node:http sends it as is (no URL normalisation of ../)
    const req = request({ host: '127.0.0.1', port, path: rawPath, method: 'GET' }, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, body: Buffer.concat(chunks) }));
    });
    req.on('error', reject);
    req.end();
  });
}

test('static server: MIME map, redirect, served folders, traversal refused', async () => {
  const server = await startServer({ port: 0 });
  const { port } = server.address();
  try {
    const root = await get(port, '/');
    assert.equal(root.status, 302);
    assert.equal(root.headers.location, '/web/');
    const index = await get(port, '/web/');
    assert.equal(index.status, 200);
    assert.match(index.headers['content-type'], /^text\/html/);
    assert.match(index.body.toString(), /<script type="importmap">/);
    assert.equal(index.headers['cross-origin-opener-policy'], 'same-origin');
    assert.equal(index.headers['cross-origin-embedder-policy'], 'require-corp');
    assert.match((await get(port, '/web/main.js')).headers['content-type'], /^text\/javascript/);
    assert.match((await get(port, '/wasm/index.mjs')).headers['content-type'], /^text\/javascript/);
    assert.match((await get(port, '/web/node_modules/three/build/three.module.js')).headers['content-type'], /^text\/javascript/);
    assert.equal((await get(port, '/web/style.css')).headers['content-type'], 'text/css; charset=utf-8');
    const w = await get(port, '/models/route_ours.safetensors');
    if (w.status === 200) assert.equal(w.headers['content-type'], 'application/octet-stream');
    const wasm = await get(port, '/wasm/dist/longmotion.wasm');
    if (wasm.status === 200) assert.equal(wasm.headers['content-type'], 'application/wasm');
    for (const p of ['/web/../README.md', '/web/%2e%2e/README.md', '/web/..%2fREADME.md', '/models/..%2f..%2fetc/passwd', '/web/%00x', '/web/..\\README.md'])
      assert.equal((await get(port, p)).status, 403, p);
    for (const p of ['/README.md', '/.git/config', '/web/.gitignore', '/cli/main.cpp', '/web/nope.js'])
      assert.equal((await get(port, p)).status, 404, p);
    assert.equal((await get(port, '/web/%E0%A4%A')).status, 400);
  } finally {
    server.close();
  }
});

test('resolvePath maps only under the served folders of the root', () => {
  assert.equal(resolvePath('/web/index.html'), `${repoRoot}/web/index.html`);
  assert.equal(resolvePath('/web/../cli/main.cpp'), 403);
  assert.equal(resolvePath('/etc/passwd'), 404);
  assert.equal(resolvePath('/wasm/dist/longmotion.wasm'), `${repoRoot}/wasm/dist/longmotion.wasm`);
});
