// The 20-run synthesis protocol: 20 start/end pairs over 5 generated rooms (seeds 1-5, parametric
// furniture) and the Drake furnished living room, each synthesized with the committed weights
// ("ours") and with linear interpolation between the same sub-goal bodies + the same optimization
// ("interp"); prints a Markdown table per run and the summary, and writes out/eval_synthesis.json.
// usage: node scripts/eval_synthesis.mjs [--cli build/longmotion] [--data ../shared/data] [--methods ours,interp] [--out FILE]
import { execFileSync } from 'node:child_process';
import { mkdirSync, writeFileSync } from 'node:fs';

const arg = (k, d) => { const i = process.argv.indexOf(k); return i > 0 ? process.argv[i + 1] : d; };
const cli = arg('--cli', 'build/longmotion');
const data = arg('--data', process.env.LONGMOTION_DATA ?? '../shared/data');
const drake = `${data}/scenes/rooms/drake_furnished_living_room.glb`;
const run = (args) => JSON.parse(execFileSync(cli, args, { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] }));
const xz = (p) => `${p[0].toFixed(3)},${p[1].toFixed(3)}`;

const cases = [];
for (let seed = 1; seed <= 5; ++seed) {
  const room = run(['inspect', 'scene', '--room', String(seed), '--parametric', '--json']);
  const t = room.generated.targets_xz;
  const scene = ['--room', String(seed)];
  // two walks from the door to the farthest targets, one sit on the first seat with a free approach
  const far = t.slice(1).map((p) => [Math.hypot(p[0] - t[0][0], p[1] - t[0][1]), p]).sort((a, b) => b[0] - a[0]);
  for (const [, p] of far.slice(0, 2)) cases.push({ scene: `room ${seed}`, args: [...scene, '--start', xz(t[0]), '--end', xz(p)], action: 'walk' });
  const seat = room.seats.find((s) => s.approach_walkable);
  if (seat) cases.push({ scene: `room ${seed}`, args: [...scene, '--start', xz(t[0]), '--end', xz([seat.center[0], seat.center[2]]), '--action', 'sit'], action: 'sit' });
}
const dscene = ['--scene', drake];
for (const [a, b] of [[[-2, -2], [2, 2]], [[2, -0.5], [-2, 1]], [[0, 1.2], [-2, -2]]])
  cases.push({ scene: 'drake', args: [...dscene, '--start', xz(a), '--end', xz(b)], action: 'walk' });
for (const target of [[0.0006, 2.3356], [1.7853, -1.6197]])
  cases.push({ scene: 'drake', args: [...dscene, '--start', '-2,-2', '--end', xz(target), '--action', 'sit'], action: 'sit' });

const rows = [];
console.log('| # | scene | action | method | non-coll | goal m | skate m/s | sit | E_col before → after | E_foot before → after |');
console.log('|---|---|---|---|---|---|---|---|---|---|');
cases.forEach((c, i) => {
  for (const method of arg('--methods', 'ours,interp').split(',')) {
    const extra = method === 'interp' ? ['--interp'] : [];
    const j = run(['synthesize', ...c.args, ...extra, '--json', '--out', 'out/eval_synthesis.glb']);
    const r = { case: i + 1, scene: c.scene, action: c.action, method, ...j };
    rows.push(r);
    console.log(`| ${i + 1} | ${c.scene} | ${c.action} | ${method} | ${j.non_collision.toFixed(4)} | ${j.goal_err_m.toFixed(3)} | ${j.foot_skate_mps.toFixed(3)} | ${j.sit_success ?? '–'} | ${j.energy_before.collision.toFixed(4)} → ${j.energy_after.collision.toFixed(4)} | ${j.energy_before.foot.toFixed(4)} → ${j.energy_after.foot.toFixed(4)} |`);
  }
});
const of = (m) => rows.filter((r) => r.method === m);
const mean = (a, f) => a.reduce((s, r) => s + f(r), 0) / a.length;
const summary = {};
for (const m of arg('--methods', 'ours,interp').split(',')) {
  const a = of(m), sits = a.filter((r) => r.action === 'sit');
  summary[m] = {
    runs: a.length,
    non_collision: mean(a, (r) => r.non_collision),
    goal_err_m: mean(a, (r) => r.goal_err_m),
    foot_skate_mps: mean(a, (r) => r.foot_skate_mps),
    sit_success: sits.length ? sits.filter((r) => r.sit_success).length / sits.length : null,
    col_lowered_every_run: a.every((r) => r.energy_after.collision <= r.energy_before.collision),
    foot_lowered_every_run: a.every((r) => r.energy_after.foot <= r.energy_before.foot),
    jerk_mps3: mean(a, (r) => r.jerk_mps3),
    contact: mean(a, (r) => r.contact),
    optimize_s: mean(a, (r) => r.timings_s.optimize),
  };
}
console.log('\n' + JSON.stringify(summary, null, 2));
mkdirSync('out', { recursive: true });
writeFileSync(arg('--out', 'out/eval_synthesis.json'), JSON.stringify({ summary, runs: rows }, null, 2));
