// Type declarations of the longmotion JavaScript API (index.mjs).
// Conventions: metres, +Y up, floor points are [x, z], headings in degrees about +Y
// (0 = facing +Z, 90 = facing +X), 30 frames per second.

export type Bytes = ArrayBuffer | Uint8Array | ArrayBufferView;

export interface Weights {
  /** pose_prior.safetensors */
  prior: Bytes;
  /** route_ours.safetensors */
  route: Bytes;
  /** pose_ours.safetensors */
  pose: Bytes;
  /** cvae_ours.safetensors */
  cvae: Bytes;
  /** motion_db.safetensors (captured walking for locomotion 'matching') */
  motion: Bytes;
}

export interface CreateOptions {
  /** The .wasm bytes. Default: read next to longmotion.mjs (Node) or fetched by the glue (browsers). */
  wasmBinary?: Bytes;
  /** Default: Node reads $LONGMOTION_MODELS or <package>/../models; browsers fetch from modelsUrl. */
  weights?: Weights;
  /** Name used for the weights in error messages (default "weights"). */
  weightsName?: string;
  /** Where to fetch the default weights (browsers; default ../models/ relative to index.mjs). */
  modelsUrl?: string | URL;
  /** URL of longmotion.mjs (default ./dist/longmotion.mjs, then ../build-wasm/wasm/longmotion.mjs). */
  moduleUrl?: string | URL;
  /** Print one checksum line per synthesis stage to stderr / console.warn ("trace <stage> n=… fnv=…"),
   *  the same lines as the CLI with LONGMOTION_TRACE=1: the first line that differs between two
   *  builds names the stage that diverged. Default false. */
  trace?: boolean;
}

/** Thrown for every error; message = what the CLI prints after "longmotion: error: ". */
export class LongMotionError extends Error {
  name: 'LongMotionError';
}

export type Point = [x: number, z: number];

export interface Step {
  action: 'walk' | 'sit' | 'lie';
  /** sit / lie: near the seat or bed to use */
  at?: Point;
  /** walk: where to go */
  to?: Point;
  /** sit / lie: time held, [0, 60] s (default 3) */
  seconds?: number;
}
export type PointHeading = [x: number, z: number] | [x: number, z: number, headingDeg: number];
export type EndAction = 'walk' | 'sit' | 'lie';

export interface SynthesisRequest {
  /** start floor point, optional facing (default: along the route) */
  start: PointHeading;
  /** end floor point (sit: near the seat to use), optional facing (walk only; default: along the
   *  arrival); required unless steps are given */
  end?: PointHeading;
  /** points the route passes through (at most 64) */
  via?: Point[];
  /** default 'walk' */
  action?: EndAction;
  /** body shape, 10 numbers in [-5, 5] (default zeros) */
  beta?: ArrayLike<number>;
  /** random seed, integer 0..2^53-1 (default 1); same request + seed → same motion */
  seed?: number;
  /** CVAE samples per sub-goal, 1..64 (default 6) */
  candidates?: number;
  /** run the scene optimizer (default true) */
  optimize?: boolean;
  /** after the optimizer: planted feet stay fixed, swing feet lift, legs solved by IK (default true) */
  footLock?: boolean;
  /** 'matching' (default): the route walked with captured walking (motion matching); 'networks':
   *  the paper's sub-goal bodies every 2 s with RouteNet + PoseNet between them. */
  locomotion?: 'matching' | 'networks';
  /** A script instead of end / action: each step starts where the previous one ended (walk to a
   *  point, sit on the seat nearest a point for `seconds` and stand up when a step follows). The
   *  CLI grammar as a string ("sit@1.3,5.7:2; walk@2.8,3") or step objects. */
  steps?: string | Step[];
  /** start / via / end points up to this many metres off the walkable area move onto it (default 0.3, 0 = strict) */
  snap?: number;
  /** linear interpolation between sub-goal bodies instead of the networks (baseline; default false) */
  interp?: boolean;
  /** the scene (default: the last one loaded or generated) */
  scene?: Scene;
}

export interface SynthesizeOptions {
  /** Called during synthesis with the stage name and the fraction done (0..1). Return false to cancel
   *  (throws "synthesize: cancelled"); an exception thrown here is rethrown by synthesize. */
  onProgress?: (stage: string, fraction: number) => boolean | void;
  scene?: Scene;
}

export interface LoadSceneOptions {
  /** default: the name's extension, else 'glb' if the bytes start with "glTF" */
  format?: 'glb' | 'gltf' | 'obj' | 'ply';
  /** the file's up axis (default 'y'; 'z': (x, y, z) ↦ (x, z, −y)) */
  up?: 'y' | 'z';
  /** file units → metres, in [1e-4, 1e4] (default 1) */
  scale?: number;
  /** used in error messages (default "scene.<format>") */
  name?: string;
}

export type Vec3 = [number, number, number];

export interface Affordance {
  object: number;
  center: Vec3;
  halfWidth: number;
  halfDepth: number;
  headingDeg: number;
}

export interface SceneInfo {
  name: string;
  triangles: number;
  boundsMin: Vec3;
  boundsMax: Vec3;
  objects: { name: string; category: string; triangles: number; boundsMin: Vec3; boundsMax: Vec3; headingDeg: number }[];
  seats: Affordance[];
  beds: Affordance[];
  prepareSeconds: { sdf: number; contactIndex: number; walkable: number };
  /** generated rooms only: size, door and mutually reachable floor points (the door first) */
  room?: { width: number; depth: number; door: Point; doorWidth: number; targets: Point[] };
}

export interface Scene {
  readonly id: number;
  readonly name: string;
  readonly info: SceneInfo;
  readonly disposed: boolean;
  mesh(): { positions: Float32Array; indices: Uint32Array; faceObject: Int32Array };
  synthesize(request: Omit<SynthesisRequest, 'scene'>, options?: SynthesizeOptions): SynthesisResult;
  dispose(): void;
}

export interface MotionParams {
  /** F×3 root translation */
  t: Float32Array;
  /** F×6 global orientation (6D) */
  r: Float32Array;
  /** F×126 local rotations of joints 1..21 (6D each) */
  pose: Float32Array;
  /** F×24 hand PCA (12 left, 12 right) */
  hands: Float32Array;
  /** 10 */
  beta: Float32Array;
}

/** The keys of `longmotion synthesize --json` (rounded to 1e-4 the same way). */
export interface SynthesisMetrics {
  scene: string;
  action: EndAction;
  frames: number;
  seconds: number;
  segments: number;
  route_length_m: number;
  non_collision: number;
  contact: number;
  penetration_mean: number;
  penetration_max: number;
  foot_skate_mps: number;
  jerk_mps3: number;
  goal_err_m: number;
  sit_success?: boolean;
  sit_gluteus_sdf_m?: number;
  energy_before?: { collision: number; foot: number; contact: number; smooth: number };
  energy_after?: { collision: number; foot: number; contact: number; smooth: number };
  timings_s: { plan: number; subgoals: number; walking: number; segments: number; optimize: number; foot_lock: number; synthesize: number };
  locomotion: 'matching' | 'networks';
  /** the motion matcher's counts (locomotion 'matching') */
  walking?: { frames: number; searches: number; switches: number; end_correction_m: number };
  /** per script step (request.steps) */
  steps?: { kind: 'walk' | 'sit' | 'lie'; frames: [number, number]; success: boolean; goal_err_m: number;
            seated_frame?: number; sit_gluteus_sdf_m?: number }[];
  /** the foot-lock stage's counts (when it ran) */
  foot_lock?: { contact_runs: number; swings_lifted: number; unreached: number; max_displacement_m: number };
  /** request points moved onto the walkable area (request.snap) */
  snapped?: { point: string; from: [number, number]; to: [number, number]; moved_m: number }[];
}

export interface SynthesisResult {
  readonly frames: number;
  readonly fps: number;
  readonly scene: Scene;
  readonly params: MotionParams;
  /** F×55×3 world joint positions (computed on first access) */
  readonly joints: Float32Array;
  readonly subgoals: { frame: number; t: Vec3 }[];
  /** planned route, (x, z) pairs */
  readonly path: Float32Array;
  readonly sit?: { seated: Point; headingDeg: number; seatHeight: number; approach: Point };
  readonly metrics: SynthesisMetrics;
  readonly disposed: boolean;
  /** posed vertices of one frame, V×3 (triangles: LongMotion.bodyFaces()) */
  vertices(frame: number): Float32Array;
  /** GLB: animated skinned body, scene meshes and gray sub-goal bodies (each optional, default on) */
  toGLB(options?: { scene?: boolean; subgoals?: boolean }): Uint8Array;
  /** motion JSON text (format "longmotion.motion", version 1) — note JSON.stringify(result) embeds it as a string */
  toJSON(): string;
  dispose(): void;
}

export interface LongMotion {
  readonly version: string;
  readonly modelsSource: string;
  readonly moduleUrl: string;
  readonly body: { name: string; joints: number; vertices: number; faces: number; stature_m: number };
  bodyFaces(): Uint32Array;
  loadScene(bytes: Bytes, options?: LoadSceneOptions): Scene;
  generateRoom(seed?: number): Scene;
  synthesize(request: SynthesisRequest, options?: SynthesizeOptions): SynthesisResult;
  /** params: t 3, r 6, pose 126, hands 24, beta 10 (169 numbers) */
  poseBody(params: ArrayLike<number>): { vertices: Float32Array; joints: Float32Array };
  memory(): { heapBytes: number; allocatedBytes: number; scenes: number; models: number; results: number };
  dispose(): void;
}

export function create(options?: CreateOptions): Promise<LongMotion>;
export default create;
