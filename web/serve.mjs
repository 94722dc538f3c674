// Static server for the web page: `npm run serve --prefix web` (or `node web/serve.mjs`), bound to
// 127.0.0.1, port $PORT or 8080. Serves the repository root so the page (/web/) reaches the
// package (/wasm/index.mjs, /wasm/dist/), the weights (/models/) and three (/web/node_modules/);
// `/` redirects to /web/. Only those folders are served; path traversal is refused.
// Sends COOP/COEP headers so the page is cross-origin isolated (SharedArrayBuffer: the Cancel
// button then stops the synthesis through onProgress; without it the page restarts the worker).
// Also imported by the tests: startServer({ port: 0, onResponse }) → http.Server.
import { createServer } from 'node:http';
import { createReadStream, statSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

export const repoRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');

export const mime = {
  '.html': 'text/html; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.map': 'application/json',
  '.json': 'application/json',
  '.wasm': 'application/wasm',
  '.glb': 'model/gltf-binary',
  '.gltf': 'model/gltf+json',
  '.safetensors': 'application/octet-stream',
  '.bin': 'application/octet-stream',
  '.obj': 'text/plain; charset=utf-8',
  '.ply': 'application/octet-stream',
  '.png': 'image/png',
  '.svg': 'image/svg+xml',
  '.txt': 'text/plain; charset=utf-8',
  '.md': 'text/plain; charset=utf-8',
};

/** URL path prefixes that are served (everything else: 404). */
export const servedPrefixes = ['/web/', '/wasm/', '/models/', '/build-wasm/wasm/'];

/**
 * Maps a URL path to a file under root, or returns an HTTP status (403 traversal / bad encoding,
 * 404 not served). Exported for the tests.
 */
export function resolvePath(urlPath, root = repoRoot) {
  let p;
  try { p = decodeURIComponent(urlPath); } catch { return 400; }
  if (p.includes('\0') || p.includes('\\')) return 403;
  const segments = p.split('/');
  if (segments.some((s) => s === '..' || s === '.')) return 403;
  if (!servedPrefixes.some((pre) => p.startsWith(pre))) return 404;
  if (segments.some((s) => s.startsWith('.') && s.length > 0)) return 404; // no dot files
  const file = path.resolve(root, '.' + p);
  if (file !== root && !file.startsWith(root + path.sep)) return 403;
  return file;
}

export function startServer({ port = Number(process.env.PORT ?? 8080), host = '127.0.0.1', root = repoRoot, onResponse, isolate = true } = {}) {
  const server = createServer((req, res) => {
    const send = (code, body, headers = {}) => {
      res.writeHead(code, { 'content-type': 'text/plain; charset=utf-8', ...headers });
      res.end(body);
      onResponse?.({ url: req.url, status: code, bytes: Buffer.byteLength(body ?? '') });
    };
    if (req.method !== 'GET' && req.method !== 'HEAD') return send(405, 'method not allowed\n', { allow: 'GET, HEAD' });
    let url;
    try { url = new URL(req.url, 'http://127.0.0.1'); } catch { return send(400, 'bad request\n'); }
    if (url.pathname === '/' || url.pathname === '/web') return send(302, '', { location: '/web/' + url.search });
    // the raw path, not url.pathname: the URL parser would silently resolve '..' segments
    let file = resolvePath(req.url.split(/[?#]/)[0], root);
    if (typeof file === 'number') return send(file, `${file === 403 ? 'forbidden' : file === 400 ? 'bad request' : 'not found'}\n`);
    let st;
    try {
      st = statSync(file);
      if (st.isDirectory()) {
        if (!url.pathname.endsWith('/')) return send(301, '', { location: url.pathname + '/' + url.search });
        file = path.join(file, 'index.html');
        st = statSync(file);
      }
    } catch { return send(404, 'not found\n'); }
    if (!st.isFile()) return send(404, 'not found\n');
    const headers = {
      'content-type': mime[path.extname(file).toLowerCase()] ?? 'application/octet-stream',
      'content-length': st.size,
      'cache-control': 'no-cache',
    };
    if (isolate) {
      headers['cross-origin-opener-policy'] = 'same-origin';
      headers['cross-origin-embedder-policy'] = 'require-corp';
      headers['cross-origin-resource-policy'] = 'same-origin';
    }
    res.writeHead(200, headers);
    if (req.method === 'HEAD') { res.end(); return; }
    const s = createReadStream(file, { highWaterMark: 1 << 20 }); // 1 MB chunks: the weights are 12 MB
    s.on('error', () => res.destroy());
    s.on('end', () => onResponse?.({ url: req.url, status: 200, bytes: st.size, file }));
    s.pipe(res);
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(port, host, () => resolve(server));
  });
}

if (process.argv[1] && path.resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  const server = await startServer().catch((e) => {
    console.error(`serve: cannot listen on 127.0.0.1:${process.env.PORT ?? 8080}: ${e.message}`);
    process.exit(1);
  });
  const { port } = server.address();
  console.log(`longmotion web page: http://127.0.0.1:${port}/web/  (serving ${repoRoot}; Ctrl-C to stop)`);
}
