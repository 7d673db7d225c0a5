#include "solve_outputs.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <exception>
#include <functional>

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/ply.h"
#include "dirclust/io/pov.h"
#include "dirclust/io/solution_io.h"
#include "dirclust/io/usd.h"
#include "dirclust/reconstruct.h"
#include "dirclust/render.h"
#include "usd_lightmaps.h"

namespace dirclust::cli {

namespace {

bool sameReconstruct(const ReconstructOptions& a, const ReconstructOptions& b) {
    return a.creaseAngleDeg == b.creaseAngleDeg && a.preserveFaceMeans == b.preserveFaceMeans &&
           a.preserveElementMeans == b.preserveElementMeans;
}

// Runs independent jobs side by side (TBB) and rethrows the error of the first failing job
// in list order, whatever the scheduling, as running them one after the other would; jobs
// after a known failure are skipped.
void runJobs(const std::vector<std::function<void()>>& jobs) {
    std::vector<std::exception_ptr> errors(jobs.size());
    std::atomic<size_t> firstError{jobs.size()};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, jobs.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k < r.end(); ++k) {
            if (k > firstError.load()) continue;
            try {
                jobs[k]();
            } catch (...) {
                errors[k] = std::current_exception();
                size_t current = firstError.load();
                while (k < current && !firstError.compare_exchange_weak(current, k)) {
                }
            }
        }
    });
    if (firstError.load() < jobs.size()) std::rethrow_exception(errors[firstError.load()]);
}

}  // namespace

ExportSummary writeSolveOutputs(const io::OutputStage& stage, const Scene& scene, const Solution& solution,
                                const ExportOptions& options, const ProgressCallback& progress) {
    ExportSummary s;
    auto step = [&](const std::string& what, double f) {
        if (progress && !progress("export " + what, f)) throw Cancelled();
    };
    io::saveSolution(solution, stage.path("solution.bin"));
    s.files.push_back("solution.bin");
    if (!options.exports) return s;
    step("lightmaps, pov, ply, render", 0);
    // One smooth field for every export that samples it (the render builds its own).
    options.lightmaps.validate();
    const RadiosityField field(scene, solution, options.lightmaps.reconstruct);
    const io::PovOptions povOptions;
    const io::PlyOptions plyOptions;
    const bool sharePov = sameReconstruct(povOptions.reconstruct, options.lightmaps.reconstruct);
    const bool sharePly = sameReconstruct(plyOptions.reconstruct, options.lightmaps.reconstruct);
    // Independent files, so they are written side by side: the lightmaps (parallel over
    // objects inside), scene.pov and scene_physical.pov, scene.ply and render.exr. Each file
    // depends only on its own inputs, so the bytes do not depend on the scheduling.
    std::vector<std::string> lightmapFiles;
    runJobs({
        [&] { lightmapFiles = io::writeLightmaps(stage, scene, solution, options.lightmaps, &field); },
        [&] { io::writePovScenes(stage, scene, solution, povOptions, sharePov ? &field : nullptr); },
        [&] { io::writePly(stage.path("scene.ply"), scene, solution, plyOptions, sharePly ? &field : nullptr); },
        [&] {
            if (!scene.camera) return;
            const int w = options.renderWidth > 0 ? options.renderWidth : scene.camera->width;
            const int h = options.renderHeight > 0 ? options.renderHeight : scene.camera->height;
            const Image image = renderSolution(scene, solution, *scene.camera, w, h);
            io::writeExrRgb(stage.path("render.exr"), image.width, image.height, image.rgb, false);
        },
    });
    step("usd", 0.9);
    // scene.usda binds each object's lightmap (UsdUVTexture, raw colour space) and carries
    // per-vertex displayColor as a fallback.
    const io::UsdExtras usdExtras = usdLightmapExtras(scene, solution, options.lightmaps, lightmapFiles, &field);
    stage.writeText("scene.usda", io::writeUsda(scene, &usdExtras));
    s.files.insert(s.files.end(), lightmapFiles.begin(), lightmapFiles.end());
    s.files.insert(s.files.end(), {"scene.pov", "scene_physical.pov", "scene.usda", "scene.ply"});
    if (scene.camera) s.files.push_back("render.exr");
    step("done", 1);
    return s;
}

}  // namespace dirclust::cli
