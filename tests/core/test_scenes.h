// Scenes built in code for the core tests (no importer involved).
#pragma once

#include "dirclust/scene_build.h"

// The builders live in the library (dirclust/scene_build.h), shared with the stability cases
// of `dirclust validate`; the tests name them through dirclust::test as before.
namespace dirclust::test {

using dirclust::addBox;
using dirclust::addFacetedBall;
using dirclust::addMaterial;
using dirclust::addQuad;

}  // namespace dirclust::test
