// The dirclust core library in one include: the scene model and building scenes in code,
// the solver and its solution, the final gather, rendering, and the math they rest on
// (vectors, spherical harmonics, BRDFs, form factors). Link dirclust::dirclust.
//
// The file formats are separate libraries with their own headers: dirclust/io/scene_io.h
// (dirclust::importers), dirclust/io/*.h writers (dirclust::exporters) and
// dirclust/validate/*.h (dirclust::validate).
#pragma once

#include "dirclust/version.h"

#include "dirclust/error.h"
#include "dirclust/log.h"
#include "dirclust/vec.h"

#include "dirclust/brdf.h"
#include "dirclust/form_factor.h"
#include "dirclust/glossy.h"
#include "dirclust/light.h"
#include "dirclust/sh.h"

#include "dirclust/scene.h"
#include "dirclust/scene_build.h"
#include "dirclust/solution.h"
#include "dirclust/solver.h"

#include "dirclust/final_gather.h"
#include "dirclust/reconstruct.h"
#include "dirclust/render.h"
#include "dirclust/visibility.h"
