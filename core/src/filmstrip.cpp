// Filmstrip: software rasterizer (near-plane clipping, z-buffer of 1/z, perspective-correct
// barycentric interpolation, Lambert + ambient) and the panel layout of a motion on a body.
#include "longmotion/filmstrip.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace lm {

namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kAmbient = 0.48f;
constexpr float kDiffuse = 0.58f;
constexpr float kCheckerM = 0.5f;    // floor square edge
constexpr float kCheckerDark = 0.86f;  // the darker squares' brightness

// Light direction in view coordinates (x right, y up, z forward): from above, a little left and
// behind the camera, so surfaces facing the viewer and the floor are lit and silhouettes shade off.
const Vec3 kLightView = Vec3(-0.35f, 0.65f, -0.68f).normalized();

struct CameraFrame {
  Vec3 eye, right, up, forward;
  float focal = 0, cx = 0, cy = 0;
};

CameraFrame cameraFrame(const FilmCamera& cam, int width, int height) {
  CameraFrame c;
  c.eye = cam.eye;
  const Vec3 f = cam.target - cam.eye;
  if (!f.allFinite() || f.norm() < 1e-6f) throw Error("filmstrip: the camera's eye and target coincide");
  c.forward = f.normalized();
  const Vec3 r = c.forward.cross(Vec3::UnitY());
  if (r.norm() < 1e-4f) throw Error("filmstrip: the camera looks straight up or down");
  c.right = r.normalized();
  c.up = c.right.cross(c.forward);
  if (!(cam.fovYDeg > 0.5f && cam.fovYDeg < 175.0f)) throw Error("filmstrip: field of view out of (0.5, 175) degrees");
  c.focal = 0.5f * float(height) / std::tan(0.5f * cam.fovYDeg * kPi / 180.0f);
  c.cx = 0.5f * float(width);
  c.cy = 0.5f * float(height);
  return c;
}

// A vertex after clipping: view position, view normal (smooth meshes), world x-z (checker).
struct ClipVert {
  float p[3];
  float n[3];
  float w[2];
};

ClipVert lerp(const ClipVert& a, const ClipVert& b, float t) {
  ClipVert o;
  for (int k = 0; k < 3; ++k) o.p[k] = a.p[k] + t * (b.p[k] - a.p[k]);
  for (int k = 0; k < 3; ++k) o.n[k] = a.n[k] + t * (b.n[k] - a.n[k]);
  for (int k = 0; k < 2; ++k) o.w[k] = a.w[k] + t * (b.w[k] - a.w[k]);
  return o;
}

// Sutherland–Hodgman against z >= zc: a triangle becomes 0, 3 or 4 vertices.
int clipNear(const ClipVert in[3], float zc, ClipVert out[4]) {
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const ClipVert& a = in[i];
    const ClipVert& b = in[(i + 1) % 3];
    const bool ina = a.p[2] >= zc, inb = b.p[2] >= zc;
    if (ina) out[n++] = a;
    if (ina != inb) out[n++] = lerp(a, b, (zc - a.p[2]) / (b.p[2] - a.p[2]));
  }
  return n;
}

struct Shading {
  bool smooth = false, checker = false;
  Vec3 flatNormal = Vec3::Zero();  // view space, facing the camera
  float colour[3] = {0, 0, 0};
};

std::uint8_t toByte(float v) { return std::uint8_t(std::clamp(v, 0.0f, 255.0f) + 0.5f); }

// Fills one clipped triangle (all z > 0) with the depth test.
void fillTriangle(FilmCanvas& cv, const CameraFrame& cf, const ClipVert& a, const ClipVert& b, const ClipVert& c,
                  const Shading& sh) {
  const ClipVert* v[3] = {&a, &b, &c};
  double sx[3], sy[3];
  float iz[3];
  for (int k = 0; k < 3; ++k) {
    const double z = v[k]->p[2];
    sx[k] = double(cf.cx) + double(cf.focal) * double(v[k]->p[0]) / z;
    sy[k] = double(cf.cy) - double(cf.focal) * double(v[k]->p[1]) / z;
    iz[k] = float(1.0 / z);
  }
  const double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sy[1] - sy[0]) * (sx[2] - sx[0]);
  if (!(std::abs(area) > 1e-12)) return;
  const int W = cv.image.width, H = cv.image.height;
  const double minx = std::min({sx[0], sx[1], sx[2]}), maxx = std::max({sx[0], sx[1], sx[2]});
  const double miny = std::min({sy[0], sy[1], sy[2]}), maxy = std::max({sy[0], sy[1], sy[2]});
  // pixel i is sampled at i + 0.5
  // (clamped to the image before the conversion: a far-off vertex must not overflow an int)
  if (!std::isfinite(minx + maxx + miny + maxy)) return;
  const int x0 = int(std::clamp(std::ceil(minx - 0.5), 0.0, double(W))), x1 = int(std::clamp(std::floor(maxx - 0.5), -1.0, double(W - 1)));
  const int y0 = int(std::clamp(std::ceil(miny - 0.5), 0.0, double(H))), y1 = int(std::clamp(std::floor(maxy - 0.5), -1.0, double(H - 1)));
  if (x0 > x1 || y0 > y1) return;
  // barycentric weight of vertex k = (A_k x + B_k y + C_k) / area, from the edge opposite k
  double A[3], B[3], C[3];
  for (int k = 0; k < 3; ++k) {
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    A[k] = (sy[i] - sy[j]) / area;
    B[k] = (sx[j] - sx[i]) / area;
    C[k] = (sx[i] * sy[j] - sx[j] * sy[i]) / area;
  }
  for (int y = y0; y <= y1; ++y) {
    const double py = y + 0.5;
    // the row's span: where each weight A_k x + (B_k y + C_k) is >= 0 (one pixel of slack each
    // side; the per-pixel test below decides)
    double lo = x0, hi = x1;
    for (int k = 0; k < 3; ++k) {
      const double r = B[k] * py + C[k];
      if (A[k] > 0) lo = std::max(lo, std::floor(-r / A[k] - 0.5) - 1.0);
      else if (A[k] < 0) hi = std::min(hi, std::ceil(-r / A[k] - 0.5) + 1.0);
      else if (r < 0) hi = lo - 1;  // an edge parallel to the row, with the row outside
    }
    if (lo > hi) continue;
    const int xa = int(lo), xb = int(hi);
    float* drow = &cv.depth[size_t(y) * size_t(W)];
    std::uint8_t* crow = &cv.image.rgb[size_t(y) * size_t(W) * 3];
    for (int x = xa; x <= xb; ++x) {
      const double px = x + 0.5;
      const float b0 = float(A[0] * px + B[0] * py + C[0]);
      const float b1 = float(A[1] * px + B[1] * py + C[1]);
      const float b2 = float(A[2] * px + B[2] * py + C[2]);
      if (b0 < 0 || b1 < 0 || b2 < 0) continue;
      const float invz = b0 * iz[0] + b1 * iz[1] + b2 * iz[2];
      if (!(invz > drow[x])) continue;
      drow[x] = invz;
      const float w0 = b0 * iz[0] / invz, w1 = b1 * iz[1] / invz, w2 = b2 * iz[2] / invz;
      Vec3 n = sh.flatNormal;
      if (sh.smooth) {
        n = Vec3(w0 * a.n[0] + w1 * b.n[0] + w2 * c.n[0], w0 * a.n[1] + w1 * b.n[1] + w2 * c.n[1],
                 w0 * a.n[2] + w1 * b.n[2] + w2 * c.n[2]);
        const float l = n.norm();
        n = l > 0 ? Vec3(n / l) : sh.flatNormal;
      }
      float s = kAmbient + kDiffuse * std::max(0.0f, n.dot(kLightView));
      if (sh.checker) {
        const float wx = w0 * a.w[0] + w1 * b.w[0] + w2 * c.w[0];
        const float wz = w0 * a.w[1] + w1 * b.w[1] + w2 * c.w[1];
        const long q = long(std::floor(wx / kCheckerM)) + long(std::floor(wz / kCheckerM));
        // the squares fade out between 8 and 16 m, where they would alias
        const float fade = std::clamp((16.0f - 1.0f / invz) / 8.0f, 0.0f, 1.0f);
        if (q & 1) s *= 1.0f - (1.0f - kCheckerDark) * fade;
      }
      std::uint8_t* p = crow + size_t(x) * 3;
      for (int k = 0; k < 3; ++k) p[k] = toByte(sh.colour[k] * s);
    }
  }
}

// 5×7 glyphs, one byte per row (bit 4 = leftmost column).
struct Glyph {
  char c;
  std::uint8_t rows[7];
};
constexpr Glyph kFont[] = {
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}}, {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}}, {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}}, {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}}, {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}}, {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C}}, {'s', {0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E}},
    {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}}, {':', {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00}},
};

const Glyph* glyphOf(char c) {
  for (const Glyph& g : kFont)
    if (g.c == c) return &g;
  return nullptr;  // space and anything else: blank
}

void checkRange(bool ok, const char* what) {
  if (!ok) throw Error(std::string("filmstrip: ") + what);
}

// Pelvis (joint 0) and hip joints of one frame, joints only.
void poseJoints(const BodyModel& body, const Motion& m, int frame, BodyWorkspace& ws) {
  BodyParams p = m.frames[size_t(frame)];
  p.beta = m.beta;
  ForwardOptions fo;
  fo.vertices = false;
  bodyForward(body, p, ws, fo);
}

}  // namespace

FilmCanvas makeFilmCanvas(int width, int height, const Rgb8& bg) {
  checkRange(width >= 1 && width <= 16384 && height >= 1 && height <= 16384, "canvas size out of [1, 16384]");
  FilmCanvas c;
  c.image = RgbImage(width, height, bg[0], bg[1], bg[2]);
  c.depth.assign(size_t(width) * size_t(height), 0.0f);
  return c;
}

void drawFilmMesh(FilmCanvas& cv, const FilmCamera& cam, const FilmMesh& mesh) {
  if (!mesh.vertices || !mesh.faces) throw Error("filmstrip: mesh without vertices or faces");
  const Points& V = *mesh.vertices;
  const Faces& F = *mesh.faces;
  const int nv = int(V.rows());
  if (mesh.normals && mesh.normals->rows() != V.rows()) throw Error("filmstrip: normals do not match the vertices");
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= nv)) throw Error("filmstrip: a face index is out of range");
  if (mesh.hidden && mesh.hidden->size() != size_t(F.rows())) throw Error("filmstrip: the hidden-face mask does not match the faces");
  if (cv.depth.size() != size_t(cv.image.width) * size_t(cv.image.height)) throw Error("filmstrip: canvas depth size mismatch");
  const CameraFrame cf = cameraFrame(cam, cv.image.width, cv.image.height);
  const float zc = std::max(cam.nearM, mesh.cutDepthM);
  if (!(zc > 0)) throw Error("filmstrip: the near plane must be in front of the camera");
  // view-space vertices, once per mesh
  cv.scratch.resize(size_t(nv) * 3);
  for (int i = 0; i < nv; ++i) {
    const Vec3 d = Vec3(V.row(i)) - cf.eye;
    cv.scratch[size_t(i) * 3 + 0] = d.dot(cf.right);
    cv.scratch[size_t(i) * 3 + 1] = d.dot(cf.up);
    cv.scratch[size_t(i) * 3 + 2] = d.dot(cf.forward);
  }
  Vec3 side = Vec3::Zero();
  if (mesh.sameSideAs) {
    const Vec3 d = *mesh.sameSideAs - cf.eye;
    side = Vec3(d.dot(cf.right), d.dot(cf.up), d.dot(cf.forward));
  }
  Shading sh;
  sh.smooth = mesh.normals != nullptr;
  sh.checker = mesh.checker;
  for (int k = 0; k < 3; ++k) sh.colour[k] = float(mesh.colour[size_t(k)]);
  for (int f = 0; f < F.rows(); ++f) {
    if (mesh.hidden && (*mesh.hidden)[size_t(f)]) continue;
    ClipVert in[3];
    for (int k = 0; k < 3; ++k) {
      const int vi = F(f, k);
      ClipVert& cvx = in[k];
      for (int a = 0; a < 3; ++a) cvx.p[a] = cv.scratch[size_t(vi) * 3 + size_t(a)];
      if (sh.smooth) {
        const Vec3 n = mesh.normals->row(vi).transpose();
        cvx.n[0] = n.dot(cf.right);
        cvx.n[1] = n.dot(cf.up);
        cvx.n[2] = n.dot(cf.forward);
      } else {
        cvx.n[0] = cvx.n[1] = cvx.n[2] = 0;
      }
      cvx.w[0] = V(vi, 0);
      cvx.w[1] = V(vi, 2);
    }
    if (in[0].p[2] < zc && in[1].p[2] < zc && in[2].p[2] < zc) continue;  // wholly behind the near plane
    const Vec3 pa(in[0].p[0], in[0].p[1], in[0].p[2]), pb(in[1].p[0], in[1].p[1], in[1].p[2]),
        pc(in[2].p[0], in[2].p[1], in[2].p[2]);
    Vec3 fn = (pb - pa).cross(pc - pa);
    const float fl = fn.norm();
    if (!(fl > 0)) continue;  // degenerate
    fn /= fl;
    // (right, up, forward) is a left-handed basis, so this cross product is minus the wound
    // normal: fn · p > 0 means the wound side faces the camera (at the origin)
    if (fn.dot(pa + pb + pc) < 0) {
      if (mesh.cullBackFaces) continue;
    } else {
      fn = -fn;  // shade the side facing the camera
    }
    if (mesh.sameSideAs && fn.dot(side - pa) <= 0) continue;  // the subject is behind this face
    sh.flatNormal = fn;
    ClipVert out[4];
    const int n = clipNear(in, zc, out);
    for (int t = 1; t + 1 < n; ++t) fillTriangle(cv, cf, out[0], out[t], out[t + 1], sh);
  }
}

void outlineDepthEdges(FilmCanvas& cv, float relative, float strength) {
  const int W = cv.image.width, H = cv.image.height;
  const std::vector<float>& d = cv.depth;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float a = d[size_t(y) * size_t(W) + size_t(x)];
      if (a <= 0) continue;  // the line goes on the nearer side, never on the background
      bool edge = false;
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int k = 0; k < 4 && !edge; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H) continue;
        const float b = d[size_t(ny[k]) * size_t(W) + size_t(nx[k])];
        edge = a >= b && a - b > relative * a;
      }
      if (!edge) continue;
      std::uint8_t* p = &cv.image.rgb[(size_t(y) * size_t(W) + size_t(x)) * 3];
      for (int k = 0; k < 3; ++k) p[k] = toByte(float(p[k]) * strength);
    }
}

std::vector<int> filmstripFrames(int frames, int panels) {
  checkRange(frames >= 1, "the motion has no frames");
  checkRange(panels >= 1, "panels must be at least 1");
  const int n = std::min(panels, frames);
  std::vector<int> idx(size_t(n), 0);
  for (int i = 0; i < n; ++i)
    idx[size_t(i)] = n == 1 ? 0 : int(std::lround(double(i) * double(frames - 1) / double(n - 1)));
  return idx;
}

void drawFilmText(RgbImage& img, int x, int y, const char* text, int scale, const Rgb8& col) {
  for (int i = 0; text[i]; ++i) {
    const Glyph* g = glyphOf(text[i]);
    if (g)
      for (int r = 0; r < 7; ++r)
        for (int c = 0; c < 5; ++c)
          if (g->rows[r] & (0x10 >> c))
            for (int sy = 0; sy < scale; ++sy)
              for (int sx = 0; sx < scale; ++sx)
                img.set(x + (6 * i + c) * scale + sx, y + r * scale + sy, col[0], col[1], col[2]);
  }
}

RgbImage renderFilmstrip(const BodyModel& body, const Motion& motion, const Scene* scene, const FilmstripOptions& o) {
  checkRange(!motion.frames.empty(), "the motion has no frames");
  checkRange(motion.fps > 0 && std::isfinite(motion.fps), "the motion's fps must be positive");
  checkRange(o.panels >= 1 && o.panels <= 256, "panels out of [1, 256]");
  checkRange(o.panelWidth >= 16 && o.panelWidth <= 4096 && o.panelHeight >= 16 && o.panelHeight <= 4096,
             "panel size out of [16, 4096]");
  checkRange(o.columns >= 0 && o.columns <= 256, "columns out of [0, 256]");
  checkRange(o.supersample >= 1 && o.supersample <= 4, "supersample out of [1, 4]");
  checkRange(std::isfinite(o.distanceM) && o.distanceM >= 0.1f && o.distanceM <= 1000, "camera distance out of [0.1, 1000] m");
  checkRange(std::isfinite(o.azimuthDeg) && std::isfinite(o.floorY), "azimuth and floor height must be finite");
  checkRange(o.elevationDeg > -89 && o.elevationDeg < 89, "elevation out of (-89, 89) degrees");
  checkRange(o.fovYDeg >= 1 && o.fovYDeg <= 170, "field of view out of [1, 170] degrees");
  checkRange(std::isfinite(o.cutAwayM) && o.cutAwayM >= 0, "cut-away distance must be >= 0");

  const std::vector<int> idx = filmstripFrames(motion.numFrames(), o.panels);
  const int n = int(idx.size());
  const int cols = o.columns > 0 ? std::min(n, o.columns) : n;
  const int rows = (n + cols - 1) / cols;
  const int PW = o.panelWidth, PH = o.panelHeight, ss = o.supersample;
  const Rgb8 bgTop = {196, 208, 224}, bgBottom = {232, 236, 242};
  RgbImage out(PW * cols, PH * rows, bgBottom[0], bgBottom[1], bgBottom[2]);

  // camera direction: the overall motion direction turned by the azimuth, raised by the elevation
  BodyWorkspace ws = makeWorkspace(body);
  poseJoints(body, motion, 0, ws);
  const Vec3 firstPelvis = ws.joints.row(0).transpose();
  const Vec3 hipAxis = (ws.joints.row(1) - ws.joints.row(2)).transpose();  // left hip − right hip
  poseJoints(body, motion, motion.numFrames() - 1, ws);
  const Vec3 lastPelvis = ws.joints.row(0).transpose();
  Vec3 dir(lastPelvis.x() - firstPelvis.x(), 0, lastPelvis.z() - firstPelvis.z());
  if (dir.norm() < 0.3f) {
    dir = hipAxis.cross(Vec3::UnitY());  // facing: for a body facing +Z the left hip is at +X
    dir.y() = 0;
  }
  dir = dir.norm() > 1e-6f ? Vec3(dir.normalized()) : Vec3::UnitZ();
  const float az = o.azimuthDeg * kPi / 180.0f, el = o.elevationDeg * kPi / 180.0f;
  const Vec3 turned(dir.x() * std::cos(az) + dir.z() * std::sin(az), 0, -dir.x() * std::sin(az) + dir.z() * std::cos(az));
  const Vec3 offset = (std::cos(el) * turned + std::sin(el) * Vec3::UnitY()).normalized();

  // Scene triangles by role: 0 floor (checkerboard, never cut away), 1 walls (same-side rule),
  // 2 furniture-sized objects (hidden whole when in front of the body), 3 larger objects (clipped
  // at the cut-away depth), 4 ceilings (not drawn).
  constexpr float kFurnitureDiagM = 3.0f;
  Faces roleF[4];
  std::vector<int> furnitureObj;  // object of each furniture face
  std::vector<Vec3> objCentre;
  if (scene && scene->triangles() > 0) {
    const Faces& SF = scene->faces;
    const Points& SV = scene->vertices;
    const int nobj = int(scene->objects.size());
    auto objectOf = [&](int f) {
      const int ob = f < int(scene->faceObject.size()) ? scene->faceObject[size_t(f)] : -1;
      return ob >= 0 && ob < nobj ? ob : -1;
    };
    std::vector<Vec3> lo(size_t(nobj), Vec3::Constant(1e30f)), hi(size_t(nobj), Vec3::Constant(-1e30f));
    for (int f = 0; f < SF.rows(); ++f)
      if (const int ob = objectOf(f); ob >= 0)
        for (int k = 0; k < 3; ++k) {
          lo[size_t(ob)] = lo[size_t(ob)].cwiseMin(Vec3(SV.row(SF(f, k))));
          hi[size_t(ob)] = hi[size_t(ob)].cwiseMax(Vec3(SV.row(SF(f, k))));
        }
    objCentre.resize(size_t(nobj));
    for (int ob = 0; ob < nobj; ++ob) objCentre[size_t(ob)] = 0.5f * (lo[size_t(ob)] + hi[size_t(ob)]);
    std::vector<int> role(size_t(SF.rows()), 3);
    int counts[5] = {0, 0, 0, 0, 0};
    for (int f = 0; f < SF.rows(); ++f) {
      const Vec3 a = SV.row(SF(f, 0)), b = SV.row(SF(f, 1)), c = SV.row(SF(f, 2));
      const Vec3 nrm = (b - a).cross(c - a);
      const float l = nrm.norm();
      const bool flat = l > 0 && std::abs(nrm.y()) > 0.9f * l;
      const bool low = std::max({std::abs(a.y() - o.floorY), std::abs(b.y() - o.floorY), std::abs(c.y() - o.floorY)}) < 0.03f;
      const int ob = objectOf(f);
      const std::string cat = ob >= 0 ? scene->objects[size_t(ob)].category : std::string();
      const bool small = ob >= 0 && (hi[size_t(ob)] - lo[size_t(ob)]).norm() < kFurnitureDiagM;
      int r = cat == "ceiling" ? 4 : flat && low ? 0 : cat == "wall" ? 1 : small ? 2 : 3;
      role[size_t(f)] = r;
      ++counts[r];
    }
    for (int r = 0; r < 4; ++r) roleF[r].resize(counts[r], 3);
    furnitureObj.resize(size_t(counts[2]));
    int fill[4] = {0, 0, 0, 0};
    for (int f = 0; f < SF.rows(); ++f) {
      const int r = role[size_t(f)];
      if (r == 2) furnitureObj[size_t(fill[2])] = objectOf(f);
      if (r < 4) roleF[r].row(fill[r]++) = SF.row(f);
    }
  }
  const Faces &floorF = roleF[0], &wallF = roleF[1], &furnitureF = roleF[2], &largeF = roleF[3];
  std::vector<std::uint8_t> objHidden(objCentre.size(), 0), furnitureHidden(furnitureObj.size(), 0);
  // no floor triangles: a floor plane y = floorY around the motion (large enough to reach the horizon)
  Points planeV;
  Faces planeF;
  if (floorF.rows() == 0) {
    const Vec3 mid = 0.5f * (firstPelvis + lastPelvis);
    const float h = 60.0f + 0.5f * (lastPelvis - firstPelvis).norm();
    planeV.resize(4, 3);
    planeV << mid.x() - h, o.floorY, mid.z() - h, mid.x() + h, o.floorY, mid.z() - h, mid.x() + h, o.floorY, mid.z() + h,
        mid.x() - h, o.floorY, mid.z() + h;
    planeF.resize(2, 3);
    planeF << 0, 1, 2, 0, 2, 3;
  }

  FilmCanvas cv = makeFilmCanvas(PW * ss, PH * ss, bgBottom);
  const Rgb8 bodyColour = {236, 122, 34}, floorColour = {238, 236, 230}, wallColour = {214, 211, 204},
             furnitureColour = {178, 172, 162};
  char label[32];
  for (int i = 0; i < n; ++i) {
    const int frame = idx[size_t(i)];
    BodyParams p = motion.frames[size_t(frame)];
    p.beta = motion.beta;
    bodyForward(body, p, ws);
    const Vec3 pelvis = ws.joints.row(0).transpose();
    const Points normals = vertexNormals(ws.vertices, body.faces);
    FilmCamera cam;
    cam.target = pelvis;
    cam.eye = pelvis + o.distanceM * offset;
    cam.fovYDeg = o.fovYDeg;
    // sky gradient, empty depth
    const int CH = cv.image.height, CW = cv.image.width;
    for (int y = 0; y < CH; ++y) {
      const float t = float(y) / float(std::max(1, CH - 1));
      std::uint8_t c[3];
      for (int k = 0; k < 3; ++k) c[k] = toByte(float(bgTop[size_t(k)]) + t * (float(bgBottom[size_t(k)]) - float(bgTop[size_t(k)])));
      for (int x = 0; x < CW; ++x) {
        std::uint8_t* q = &cv.image.rgb[(size_t(y) * size_t(CW) + size_t(x)) * 3];
        q[0] = c[0]; q[1] = c[1]; q[2] = c[2];
      }
    }
    std::fill(cv.depth.begin(), cv.depth.end(), 0.0f);
    const float cut = std::max(cam.nearM, o.distanceM - o.cutAwayM);
    FilmMesh m;
    m.checker = true;
    m.colour = floorColour;
    if (floorF.rows() > 0) {
      m.vertices = &scene->vertices;
      m.faces = &floorF;
    } else {
      m.vertices = &planeV;
      m.faces = &planeF;
    }
    drawFilmMesh(cv, cam, m);
    m.checker = false;
    m.cutDepthM = cut;
    if (wallF.rows() > 0) {
      m.vertices = &scene->vertices;
      m.faces = &wallF;
      m.colour = wallColour;
      m.cutDepthM = 0;
      m.sameSideAs = &pelvis;
      drawFilmMesh(cv, cam, m);
      m.cutDepthM = cut;
      m.sameSideAs = nullptr;
    }
    if (largeF.rows() > 0) {
      m.vertices = &scene->vertices;
      m.faces = &largeF;
      m.colour = furnitureColour;
      drawFilmMesh(cv, cam, m);
    }
    if (furnitureF.rows() > 0) {
      for (size_t ob = 0; ob < objCentre.size(); ++ob)
        objHidden[ob] = (objCentre[ob] - cam.eye).dot(-offset) < o.distanceM - o.cutAwayM;
      for (size_t f = 0; f < furnitureObj.size(); ++f) furnitureHidden[f] = objHidden[size_t(furnitureObj[f])];
      m.vertices = &scene->vertices;
      m.faces = &furnitureF;
      m.colour = furnitureColour;
      m.cutDepthM = 0;
      m.hidden = &furnitureHidden;
      drawFilmMesh(cv, cam, m);
      m.hidden = nullptr;
    }
    FilmMesh bm;
    bm.vertices = &ws.vertices;
    bm.faces = &body.faces;
    bm.normals = &normals;
    bm.colour = bodyColour;
    bm.cullBackFaces = true;
    drawFilmMesh(cv, cam, bm);
    outlineDepthEdges(cv, 0.025f, 0.35f);

    // average ss×ss blocks into the panel's cell
    const int ox = (i % cols) * PW, oy = (i / cols) * PH;
    for (int y = 0; y < PH; ++y)
      for (int x = 0; x < PW; ++x) {
        int sum[3] = {0, 0, 0};
        for (int sy = 0; sy < ss; ++sy)
          for (int sx = 0; sx < ss; ++sx) {
            const std::uint8_t* q = &cv.image.rgb[((size_t(y) * size_t(ss) + size_t(sy)) * size_t(CW) + size_t(x) * size_t(ss) + size_t(sx)) * 3];
            for (int k = 0; k < 3; ++k) sum[k] += q[k];
          }
        const int div = ss * ss;
        out.set(ox + x, oy + y, std::uint8_t((sum[0] + div / 2) / div), std::uint8_t((sum[1] + div / 2) / div),
                std::uint8_t((sum[2] + div / 2) / div));
      }
    for (int x = 0; x < PW; ++x) {
      out.set(ox + x, oy, 150, 150, 150);
      out.set(ox + x, oy + PH - 1, 150, 150, 150);
    }
    for (int y = 0; y < PH; ++y) {
      out.set(ox, oy + y, 150, 150, 150);
      out.set(ox + PW - 1, oy + y, 150, 150, 150);
    }
    if (o.labels) {
      std::snprintf(label, sizeof label, "%.1f s", double(frame) / double(motion.fps));
      const int len = int(std::string(label).size());
      const int scale = PH >= 200 ? 2 : 1;
      // a light box behind the text
      for (int y = 0; y < 7 * scale + 6; ++y)
        for (int x = 0; x < 6 * len * scale + 5; ++x) {
          const int X = ox + 4 + x, Y = oy + 4 + y;
          if (X >= ox + PW - 1 || Y >= oy + PH - 1) continue;
          std::uint8_t* q = &out.rgb[(size_t(Y) * size_t(out.width) + size_t(X)) * 3];
          for (int k = 0; k < 3; ++k) q[k] = std::uint8_t((int(q[k]) + 3 * 255) / 4);
        }
      drawFilmText(out, ox + 7, oy + 7, label, scale, Rgb8{30, 30, 30});
    }
  }
  return out;
}

}  // namespace lm
