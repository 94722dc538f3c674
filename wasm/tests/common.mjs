// Shared set-up of the wasm tests: paths (overridable by environment) and the default request.
import { existsSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

export const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
/** the native CLI to compare with ($LONGMOTION_CLI, default build/longmotion) */
export const cli = process.env.LONGMOTION_CLI ?? path.join(root, 'build/longmotion');
/** weights: $LONGMOTION_MODELS, default <repo>/models (index.mjs reads the same) */
export const modelsDir = process.env.LONGMOTION_MODELS ?? path.join(root, 'models');
export const weightFiles = ['pose_prior', 'route_ours', 'pose_ours', 'cvae_ours', 'motion_db'].map((n) => path.join(modelsDir, `${n}.safetensors`));
const missing = weightFiles.filter((f) => !existsSync(f));
/** a skip reason when the trained weights are not there (node:test `skip` option), else false */
export const noWeights = missing.length ? `weights missing: ${missing.join(', ')} (set LONGMOTION_MODELS)` : false;

/** The default request (also wasm/bench.mjs): room 7, from the door across the room, 3 segments ≈ 6 s. */
export const defaultRoom = 7;
export const defaultRequest = { start: [0.5, 4.63], end: [2.9, 1.0], seed: 1 };
export const defaultCliArgs = ['--room', '7', '--start', '0.5,4.63', '--end', '2.9,1.0', '--seed', '1'];
/** A cheap request (one short segment, no optimizer) for loops. */
export const shortRequest = { start: [0.5, 4.63], end: [1.3, 4.0], seed: 3, candidates: 1, optimize: false };
