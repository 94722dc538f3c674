// Measures the page in headless Chromium: time from page load to the first motion for the default
// request (room 7, door → sofa, sit; /web/?autorun), per phase, and the bytes the page downloads.
//   node web/measure.mjs [--repeat N] [--json]
// Environment: CHROMIUM (default /usr/bin/chromium). Each run uses a fresh browser (cold cache).
import { existsSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import os from 'node:os';
import path from 'node:path';

import { startServer, repoRoot } from './serve.mjs';

const args = process.argv.slice(2);
const repeat = Number(args[args.indexOf('--repeat') + 1] || 1) || 1;
const asJson = args.includes('--json');
const chromium = process.env.CHROMIUM ?? '/usr/bin/chromium';
if (!existsSync(chromium)) { console.error(`measure: no ${chromium} (set CHROMIUM)`); process.exit(1); }
const { chromium: pw } = await import(path.join(repoRoot, 'web/node_modules/playwright-core/index.mjs'));

let served = [];
const server = await startServer({ port: 0, onResponse: (r) => served.push(r) });
const runs = [];
try {
  for (let i = 0; i < repeat; ++i) {
    served = [];
    const browser = await pw.launch({ executablePath: chromium, args: ['--no-sandbox'] });
    try {
      const p = await browser.newPage({ viewport: { width: 1280, height: 800 } });
      await p.goto(`http://127.0.0.1:${server.address().port}/web/?autorun&autoplay=0`);
      await p.waitForFunction(() => window.longmotionPage.lastResult?.drawn || window.longmotionPage.lastError, null, { timeout: 120000, polling: 50 });
      const s = await p.evaluate(() => ({ t: window.longmotionPage.timings, e: window.longmotionPage.lastError, r: window.longmotionPage.lastResult }));
      if (s.e) throw new Error(`the default request failed: ${s.e}`);
      const bytes = { wasm: 0, weights: 0, js: 0, three_js: 0, other: 0, total: 0, requests: served.length };
      for (const r of served) {
        const ext = path.extname(new URL(r.url, 'http://x').pathname);
        bytes[ext === '.wasm' ? 'wasm' : ext === '.safetensors' ? 'weights' : ext === '.js' || ext === '.mjs' ? 'js' : 'other'] += r.bytes;
        if (r.url.includes('/node_modules/three/')) bytes.three_js += r.bytes;
        bytes.total += r.bytes;
      }
      runs.push({
        first_motion_s: s.t.firstFrame.at / 1000,
        wasm_and_weights_s: s.t.wasm.at / 1000,
        room_s: s.t.room.ms / 1000,
        synthesis_s: s.t.synth.ms / 1000,
        glb_and_first_frame_s: (s.t.glbLoad.ms + s.t.firstFrame.ms) / 1000,
        frames: s.r.frames,
        bytes,
      });
    } finally {
      await browser.close();
    }
  }
} finally {
  server.close();
}
const med = (k) => { const v = runs.map((r) => r[k]).sort((a, b) => a - b); return +v[Math.floor(v.length / 2)].toFixed(2); };
let commit = 'unknown';
try { commit = execFileSync('git', ['-C', repoRoot, 'rev-parse', '--short', 'HEAD'], { encoding: 'utf8' }).trim(); } catch { /* not a checkout */ }
const summary = {
  date: new Date().toISOString(), commit, cpus: os.cpus().length, load_avg: os.loadavg().map((x) => +x.toFixed(2)), runs: runs.length,
  median: Object.fromEntries(['first_motion_s', 'wasm_and_weights_s', 'room_s', 'synthesis_s', 'glb_and_first_frame_s'].map((k) => [k, med(k)])),
  all_first_motion_s: runs.map((r) => +r.first_motion_s.toFixed(2)), frames: runs[0].frames, bytes: runs[0].bytes,
};
if (asJson) console.log(JSON.stringify(summary));
else {
  const m = summary.median, b = summary.bytes, mb = (x) => (x / 1e6).toFixed(2) + ' MB';
  console.log(`page load → first motion (default request, ${summary.frames} frames): ${m.first_motion_s} s median of ${runs.length} [${summary.all_first_motion_s.join(', ')}]`);
  console.log(`  wasm + weights ready ${m.wasm_and_weights_s} s, room ${m.room_s} s, synthesis ${m.synthesis_s} s, GLB + first frame ${m.glb_and_first_frame_s} s`);
  console.log(`  download ${mb(b.total)}: wasm ${mb(b.wasm)}, weights ${mb(b.weights)}, JS ${mb(b.js)} (three ${mb(b.three_js)}), other ${mb(b.other)}; ${b.requests} requests`);
  console.log(`  commit ${commit}, ${summary.date}, ${summary.cpus} CPUs, load average ${summary.load_avg.join(' ')}`);
}
