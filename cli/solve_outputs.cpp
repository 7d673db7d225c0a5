#include "solve_outputs.h"

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/ply.h"
#include "dirclust/io/pov.h"
#include "dirclust/io/solution_io.h"
#include "dirclust/io/usd.h"
#include "dirclust/render.h"
#include "usd_lightmaps.h"

namespace dirclust::cli {

ExportSummary writeSolveOutputs(const io::OutputStage& stage, const Scene& scene, const Solution& solution,
                                const ExportOptions& options, const ProgressCallback& progress) {
    ExportSummary s;
    auto step = [&](const std::string& what, double f) {
        if (progress && !progress("export " + what, f)) throw Cancelled();
    };
    io::saveSolution(solution, stage.path("solution.bin"));
    s.files.push_back("solution.bin");
    if (!options.exports) return s;
    step("lightmaps", 0);
    const std::vector<std::string> lightmapFiles = io::writeLightmaps(stage, scene, solution, options.lightmaps);
    s.files.insert(s.files.end(), lightmapFiles.begin(), lightmapFiles.end());
    step("pov", 0.5);
    io::writePovScenes(stage, scene, solution, io::PovOptions{});
    s.files.insert(s.files.end(), {"scene.pov", "scene_physical.pov"});
    // scene.usda binds each object's lightmap (UsdUVTexture, raw colour space) and carries
    // per-vertex displayColor as a fallback.
    const io::UsdExtras usdExtras = usdLightmapExtras(scene, solution, options.lightmaps, lightmapFiles);
    stage.writeText("scene.usda", io::writeUsda(scene, &usdExtras));
    s.files.push_back("scene.usda");
    io::writePly(stage.path("scene.ply"), scene, solution);
    s.files.push_back("scene.ply");
    if (scene.camera) {
        step("render", 0.8);
        const int w = options.renderWidth > 0 ? options.renderWidth : scene.camera->width;
        const int h = options.renderHeight > 0 ? options.renderHeight : scene.camera->height;
        const Image image = renderSolution(scene, solution, *scene.camera, w, h);
        io::writeExrRgb(stage.path("render.exr"), image.width, image.height, image.rgb, false);
        s.files.push_back("render.exr");
    }
    step("done", 1);
    return s;
}

}  // namespace dirclust::cli
