// Validates a GLB file with the Khronos glTF validator (npm gltf-validator, installed in web/).
//   node tests/js/validate_glb.mjs FILE.glb [--json]
// Prints a one-line summary (errors, warnings, infos, hints) and every error/warning message;
// --json prints the whole report. Exit status: 0 if numErrors == 0, 1 on validation errors,
// 2 on usage or I/O problems (validator missing, unreadable file).
import { readFile } from 'node:fs/promises';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const webDir = process.env.LM_WEB_DIR || path.resolve(here, '..', '..', 'web');

const args = process.argv.slice(2);
const json = args.includes('--json');
const file = args.find((a) => !a.startsWith('--'));
if (!file) {
  console.error('usage: node validate_glb.mjs FILE.glb [--json]');
  process.exit(2);
}

let validator;
try {
  validator = createRequire(path.join(webDir, 'package.json'))('gltf-validator');
} catch (e) {
  console.error(`validate_glb: cannot load gltf-validator from ${webDir}/node_modules (run the setup): ${e.message}`);
  process.exit(2);
}

let bytes;
try {
  bytes = new Uint8Array(await readFile(file));
} catch (e) {
  console.error(`validate_glb: ${file}: ${e.message}`);
  process.exit(2);
}

const report = await validator.validateBytes(bytes, {
  uri: path.basename(file),
  maxIssues: 1000,
  format: 'glb',
  externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri} not allowed`)),
});

const is = report.issues;
if (json) {
  console.log(JSON.stringify(report, null, 2));
} else {
  const info = report.info || {};
  console.log(`${file}: validator ${report.validatorVersion}: ${is.numErrors} errors, ${is.numWarnings} warnings, ` +
              `${is.numInfos} infos, ${is.numHints} hints` +
              (info.drawCallCount !== undefined ? ` (draw calls ${info.drawCallCount}, animations ${info.animationCount}, ` +
               `max influences ${info.maxInfluences})` : ''));
  const sev = ['error', 'warning', 'info', 'hint'];
  for (const m of is.messages) console.log(`  ${sev[m.severity] || m.severity}: ${m.code} ${m.pointer || ''}: ${m.message}`);
}
process.exit(is.numErrors > 0 ? 1 : 0);
