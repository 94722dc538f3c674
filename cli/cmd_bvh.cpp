// `longmotion inspect bvh FILE`: retargets a BVH clip onto the default body and reports how
// faithful the result is; --out writes the motion on the body as a GLB for viewing.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/bvh.h"
#include "longmotion/filmstrip.h"
#include "longmotion/gait_metrics.h"
#include "longmotion/gltf_export.h"
#include "longmotion/mannequin.h"
#include "longmotion/metrics.h"
#include "longmotion/retarget.h"

namespace lm::cli {

int inspectBvh(const std::vector<std::string>& argv) {
  if (argv.empty() || argv[0] == "--help" || argv[0] == "-h") {
    std::printf(
        "usage: longmotion inspect bvh FILE.bvh [--out FILE.glb] [--film FILE.png [--film-frames N]] [--json] [--mirror]\n"
        "         [--no-beta]\n"
        "  Parses a BVH clip (CMU ASF, CMU MotionBuilder-friendly, DAZ-friendly or iClone CC_Base\n"
        "  skeletons), retargets it onto the default body at 30 fps with beta fitted to the subject's\n"
        "  bone lengths, and reports frames, fps, seconds, bone_direction_cos_p05 (5th percentile of\n"
        "  the cosine between our bones and the source's), foot_floor_err_m (median lowest-foot height\n"
        "  over stance frames), beta and realism (the realism ruler, docs/metrics.md). --mirror writes the\n"
        "  left-right mirror image. --film renders a filmstrip PNG of N (default 8) evenly spaced frames on\n"
        "  a checkerboard floor.\n");
    return argv.empty() ? 2 : 0;
  }
  Args a(argv, {"json", "mirror", "no-beta"}, {"out", "film", "film-frames"}, "inspect bvh");
  const int filmFrames = a.integer("film-frames", 8, 1, 256);
  if (a.positional().size() != 1) throw Error("inspect bvh: expected one BVH file");
  const std::string path = a.positional()[0];
  const BvhClip clip = loadBvh(path);
  const BodyModel model = buildMannequin();
  RetargetOptions opts;
  opts.fitBeta = !a.has("no-beta");
  RetargetReport rep;
  Motion m = retargetBvh(clip, model, opts, &rep, path);
  if (a.has("mirror")) m = mirrorMotion(m);
  nlohmann::json j;
  j["file"] = path;
  j["skeleton"] = conventionName(rep.convention);
  j["source_joints"] = clip.joints.size();
  j["source_frames"] = rep.sourceFrames;
  j["source_fps"] = rep.sourceFps;
  j["trimmed_source_frames"] = rep.trimmedFrames;
  j["frames"] = m.numFrames();
  j["fps"] = m.fps;
  j["seconds"] = m.seconds();
  j["bone_direction_cos_p05"] = rep.boneDirectionCosP05;
  j["bone_direction_cos_min"] = rep.boneDirectionCosMin;
  j["offset_direction_cos_p05"] = rep.offsetDirectionCosP05;
  j["foot_floor_err_m"] = rep.footFloorErrM;
  j["bone_length_rms_m"] = rep.boneLengthRmsM;
  j["leg_scale"] = rep.legScale;
  j["beta"] = std::vector<float>(m.beta.data(), m.beta.data() + kBetas);
  BodyWorkspace ws = makeWorkspace(model);  // the realism ruler on the retargeted clip (its feet stand on y = 0)
  const GaitMetrics g = gaitMetrics(poseMotion(model, m, false).joints, m.fps, 0.f, footRest(model, m.beta, ws));
  j["realism"] = nlohmann::json::parse(gaitMetricsJson(g));
  if (a.has("out")) {
    GlbContent c;
    c.bodies.push_back(makeGlbBody(model, m.beta, m.frames, m.fps, "retargeted"));
    writeGlb(a.get("out"), c);
    j["out"] = a.get("out");
  }
  if (a.has("film")) {
    FilmstripOptions fo;
    fo.panels = filmFrames;
    writePng(a.get("film"), renderFilmstrip(model, m, nullptr, fo));
    j["film"] = a.get("film");
  }
  if (a.has("json")) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("%s: %s skeleton, %d source frames at %.1f fps -> %d frames at %.0f fps (%.2f s)\n", path.c_str(),
                conventionName(rep.convention), rep.sourceFrames, rep.sourceFps, m.numFrames(), m.fps, m.seconds());
    std::printf("  bone direction cos p05 %.4f (min %.4f), foot floor error %.3f m, bone length rms %.3f m\n",
                rep.boneDirectionCosP05, rep.boneDirectionCosMin, rep.footFloorErrM, rep.boneLengthRmsM);
    std::printf("  realism: toe skate %.3f m/s, contact %.2f, swing clearance %.3f m, step %.2f m, cadence %.1f /min, speed %.2f m/s, "
                "knee range %.1f deg\n", g.footSkateToeMps, g.contactFraction, g.swingClearanceM, g.stepLengthM, g.cadenceSpm, g.speedMps,
                g.kneeFlexionRangeDeg);
    if (a.has("out")) std::printf("  wrote %s\n", a.get("out").c_str());
    if (a.has("film")) std::printf("  wrote %s\n", a.get("film").c_str());
  }
  return 0;
}

}  // namespace lm::cli
