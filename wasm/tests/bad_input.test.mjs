// The JavaScript rows of docs/bad-input.md: each row's input expression must throw a
// LongMotionError with exactly the row's message, and the instance must keep working afterwards
// (the module is never aborted). Rows whose input bypasses index.mjs (raw module calls) check the
// C++ side's own validation of NaN, infinity and ranges.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';

import { create, LongMotionError } from '../index.mjs';
import { root, noWeights } from './common.mjs';

let lm, room;
before(async () => {
  if (noWeights) return;
  lm = await create();
  room = lm.generateRoom(7);
});
after(() => lm && lm.dispose());

const enc = new TextEncoder();
const bytes = (text) => enc.encode(text);
const raw = (r) => {
  if (r && typeof r === 'object' && typeof r.error === 'string') throw new LongMotionError(r.error);
  return r;
};

/** Rows of the table whose test column is bad_input.test.mjs: { expr, message }. */
function rows() {
  const doc = readFileSync(path.join(root, 'docs/bad-input.md'), 'utf8');
  const out = [];
  for (const line of doc.split('\n')) {
    if (!line.startsWith('| ') || !line.trimEnd().endsWith('| bad_input.test.mjs |')) continue;
    const cells = line.split(' | ');
    const expr = /`(.*)`/.exec(cells[1]);
    const msg = /^`(.*)`$/.exec(cells[2]);
    assert.ok(expr && msg, `malformed row: ${line}`);
    out.push({ expr: expr[1], message: msg[1] });
  }
  return out;
}

test('docs/bad-input.md JavaScript rows: exact messages, the instance survives', { skip: noWeights }, () => {
  const all = rows();
  assert.ok(all.length >= 10, `only ${all.length} rows found`);
  const box = bytes('v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 2 3 4\n');
  for (const { expr, message } of all) {
    // eslint-disable-next-line no-new-func
    const run = new Function('lm', 'room', 'bytes', 'raw', `return (${expr});`);
    assert.throws(() => run(lm, room, bytes, raw), (e) => {
      assert.ok(e instanceof LongMotionError, `${expr}: LongMotionError, got ${e && e.constructor && e.constructor.name}: ${e && e.message}`);
      assert.equal(e.message, message, expr);
      return true;
    });
    // still alive: a small scene loads and the heap answers
    lm.loadScene(box, { format: 'obj' }).dispose();
    assert.ok(lm.memory().heapBytes > 0);
  }
});
