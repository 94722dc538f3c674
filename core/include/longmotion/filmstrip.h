// longmotion — filmstrip: a motion as a row (or grid) of rendered panels, so a person sees it
// without a 3D viewer.
//
// A small software rasterizer: a perspective camera (+Y up), a z-buffer holding 1/depth, triangles
// clipped against the near plane and filled with barycentric weights (depth and attributes
// interpolated perspective-correctly), two-sided Lambert shading with one camera-relative
// directional light plus ambient, flat (face) or smooth (per-vertex) normals. Everything runs on
// the calling thread; the same inputs give the same bytes. Buffers grow per canvas, never per
// triangle.
//
// A filmstrip panel shows the posed body (orange, smooth-shaded) of one frame, the scene's
// triangles (furniture and walls neutral, flat-shaded) and the floor as a light checkerboard of
// 0.5 m squares in world x-z (fading out from 8 to 16 m away, against moiré), so foot sliding shows
// against the squares. A scene's floor is its horizontal triangles within 3 cm of
// FilmstripOptions::floorY; without a scene, or with no such triangle, a floor plane y = floorY
// reaching the horizon is drawn. So that walls and furniture between camera and body do not hide
// it: wall faces (category "wall") show only where camera and pelvis lie on the same side of
// them; a furniture-sized object (bounding box diagonal under 3 m) whose box centre is nearer to
// the camera than the pelvis by more than cutAwayM is not drawn; larger objects are clipped at
// that depth; "ceiling" objects are not drawn. Silhouettes get a dark outline (depth edges).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/common.h"
#include "longmotion/png_write.h"
#include "longmotion/retarget.h"
#include "longmotion/scene.h"

namespace lm {

using Rgb8 = std::array<std::uint8_t, 3>;

/// A perspective camera looking from eye at target with +Y up (eye − target must not be vertical).
struct FilmCamera {
  Vec3 eye = Vec3(0, 1, 4);
  Vec3 target = Vec3(0, 1, 0);
  float fovYDeg = 40.0f;  ///< vertical field of view
  float nearM = 0.05f;    ///< near plane: points closer than this along the view axis are clipped
};

/// Colour and depth of one view. depth holds 1/z per pixel (z = distance along the view axis);
/// 0 means empty, so larger is nearer. scratch holds the mesh's view-space vertices while drawing.
struct FilmCanvas {
  RgbImage image;
  std::vector<float> depth;
  std::vector<float> scratch;
};

/// A canvas of width × height (each in [1, 16384]) filled with `background`, depth empty.
/// Throws lm::Error for a size out of range.
FilmCanvas makeFilmCanvas(int width, int height, const Rgb8& background);

/// One triangle mesh to draw. Pointers are borrowed for the call.
struct FilmMesh {
  const Points* vertices = nullptr;  ///< V×3 world positions
  const Faces* faces = nullptr;      ///< F×3 indices into vertices (either winding)
  const Points* normals = nullptr;   ///< V×3 unit vertex normals (smooth shading), or null: flat
  Rgb8 colour = {200, 200, 200};
  bool checker = false;   ///< modulate by a 0.5 m world x-z checkerboard (floors)
  float cutDepthM = 0;    ///< clip away everything nearer than this along the view axis (0: the camera's near plane)
  /// When set, a triangle is drawn only if this world point and the camera lie on the same side
  /// of its plane: of a wall, only the faces behind the subject show, never those between.
  const Vec3* sameSideAs = nullptr;
  const std::vector<std::uint8_t>* hidden = nullptr;  ///< per face (F entries): nonzero = not drawn
  /// Skip faces whose winding is clockwise as seen from the camera (closed meshes wound
  /// counter-clockwise from outside, like a BodyModel's): half the work, the same picture.
  bool cullBackFaces = false;
};

/// Draws the mesh into the canvas with the z-buffer test (nearer wins; on equal depth the earlier
/// triangle stays). Triangles are clipped against the plane z = max(camera.nearM, cutDepthM), so a
/// triangle entirely behind it draws nothing and one crossing it draws only its visible part.
/// Pixel (x, y) samples the point (x + 0.5, y + 0.5), y downwards. Throws lm::Error when a face
/// index is out of range or normals or the hidden mask do not match the mesh.
void drawFilmMesh(FilmCanvas& canvas, const FilmCamera& camera, const FilmMesh& mesh);

/// Darkens pixels where the depth jumps (silhouettes and creases seen edge-on): a pixel whose
/// 1/z differs from a 4-neighbour's by more than `relative` of the larger one becomes
/// `strength` × its colour; empty-to-surface borders count.
void outlineDepthEdges(FilmCanvas& canvas, float relative = 0.08f, float strength = 0.35f);

struct FilmstripOptions {
  int panels = 8;          ///< panels (evenly spaced frames, first and last included); [1, 256]
  int panelWidth = 320;    ///< pixels per panel, [16, 4096]
  int panelHeight = 400;
  int columns = 0;         ///< 0: one row; else rows of at most `columns` panels
  float distanceM = 3.5f;  ///< camera distance from the pelvis, the same for every panel
  /// Camera direction about +Y from the overall motion direction (the first-to-last pelvis
  /// displacement in x-z, or the first frame's facing when that is under 0.3 m): 0 = in front,
  /// 90 = the body's left side, 180 = behind.
  float azimuthDeg = 60.0f;
  float elevationDeg = 15.0f;  ///< camera height angle above the pelvis
  float fovYDeg = 36.0f;
  float floorY = 0.0f;         ///< floor height (design convention y = 0)
  float cutAwayM = 0.6f;       ///< scene cut-away in front of the pelvis (see the file comment)
  int supersample = 2;         ///< render at k× and average k×k blocks (anti-aliasing); [1, 4]
  bool labels = true;          ///< each panel's time in seconds ("1.3 s") at its top left
};

/// Frame indices of the panels: min(panels, frames) indices round(i (F − 1) / (n − 1)), first and
/// last included (n = 1: frame 0). Throws lm::Error for no frames or panels < 1.
std::vector<int> filmstripFrames(int frames, int panels);

/// Renders the motion on the body as a filmstrip: panel i shows frame filmstripFrames(...)[i]
/// seen from a camera that looks at that frame's pelvis from the fixed direction and distance of
/// the options; panels fill rows of `columns` (or one row) left to right. The image is
/// (panelWidth · cols) × (panelHeight · rows) with cols = min(n, columns or n), rows = ⌈n / cols⌉
/// (n = the number of panels); unused cells are background. Each panel has a 1-pixel grey
/// border. sceneOrNull may be null (floor only). Throws lm::Error for an empty motion or options
/// out of range.
RgbImage renderFilmstrip(const BodyModel& body, const Motion& motion, const Scene* sceneOrNull,
                         const FilmstripOptions& options = {});

/// Draws text (digits, '.', 's', '-', ':', space; other characters as blanks) with the built-in
/// 5×7 font scaled by `scale`, top-left corner at (x, y); clipped to the image.
void drawFilmText(RgbImage& image, int x, int y, const char* text, int scale, const Rgb8& colour);

}  // namespace lm
