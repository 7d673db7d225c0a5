// Push and pull (paper 3.4): what clusters and coarse elements received goes down to the
// leaves (the immediate push of E⊥ impulses, shared by normal slots, or the stored SH), the
// leaves compute their radiosity or glossy intensity, and the result goes back up.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "sweeps/sweeps.h"

namespace dirclust::detail {

/// Leaves whose normal is within this of their root's (cosine) share the root's push: the
/// cosine factors then differ by at most ~1e-12 relative.
constexpr double kSameNormal = 1 - 1e-12;

void Sweeps::pushFromClusters(uint32_t leafCluster, const Vec3& nrm, Rgb& surface, Rgb& light, int gorder, double* gs,
                            double* gl, double* y, uint32_t stop) const {
    const size_t gn = gorder >= 0 ? size_t(shCount(gorder)) : 0;
    // Local sums (the references could alias the arrays read here, which would keep the
    // compiler storing them at every link), and the links' directions from the compact
    // pushDirection array (a quarter of a Link's bytes: this loop is memory-bound).
    double s0 = 0, s1 = 0, s2 = 0, l0 = 0, l1 = 0, l2 = 0;
    for (uint32_t c = leafCluster; c != stop; c = h.clusters[c].parent) {
        const uint32_t end = clusterLinkBegin[c + 1];
        for (uint32_t li = clusterLinkBegin[c]; li < end; ++li) {
            const std::array<float, 4>& d = pushDirection[li - firstClusterLink];
            const double t = -(nrm.x * double(d[0]) + nrm.y * double(d[1]) + nrm.z * double(d[2]));
            if (t <= 0) continue;
            const auto& p = impulse[li];
            const bool fromLight = d[3] != 0;
            if (fromLight) {
                l0 += p[0] * t;
                l1 += p[1] * t;
                l2 += p[2] * t;
            } else {
                s0 += p[0] * t;
                s1 += p[1] * t;
                s2 += p[2] * t;
            }
            if (gorder >= 0) {
                shEvaluate(gorder, Vec3{double(d[0]), double(d[1]), double(d[2])}, y);
                double* g = fromLight ? gl : gs;
                for (int ch = 0; ch < 3; ++ch)
                    for (size_t i = 0; i < gn; ++i) g[size_t(ch) * gn + i] += p[size_t(ch)] * y[i];
            }
        }
    }
    surface += Rgb(s0, s1, s2);
    light += Rgb(l0, l1, l2);
}

void Sweeps::pushPull(bool unit) {
    const bool stored = options.gather == GatherMode::StoredIncoming;
    if (stored) pushStoredDown();
    // Immediate push: a leaf receives, through every cluster above it, the impulse E⊥ of
    // each of that cluster's links times its own cosine. The sum depends only on the leaf's
    // normal and cluster chain, so it is computed once per root element and shared by the
    // root's leaves that keep its normal (all of them on a planar face): 3.4× fewer walks
    // over the cluster links on `cubes`. Glossy leaves keep the directions themselves.
    // Further, where a cluster has fewer distinct normals below it than roots (its normal
    // slots, buildNormalSlots), its links are summed once per normal, top-down one level at
    // a time, instead of once per root: on `cubes` (six normals) the push was a tenth of
    // the solve.
    bool rootsFirst = !stored;
    for (size_t i = 0; rootsFirst && i < h.roots.size(); ++i) rootsFirst = h.roots[i] == i;  // root i is element i
    std::vector<std::array<Rgb, 2>> rootPush;
    if (rootsFirst) pushToRoots(rootPush);
    pushToLeaves(unit, rootsFirst, rootPush);
    if (unit) return;
    pullElements();
    pullClusters(false);
}

void Sweeps::pushStoredDown() {
    const size_t n = size_t(shCount(h.clusterOrder));
    // Push the stored distributions down once (pre-order: parents before children).
    for (size_t c = 1; c < h.clusters.size(); ++c) {
        const size_t p = h.clusters[c].parent;
        for (size_t i = 0; i < 3 * n; ++i) {
            h.clusterStored[c * 3 * n + i] += h.clusterStored[p * 3 * n + i];
            h.clusterStoredLight[c * 3 * n + i] += h.clusterStoredLight[p * 3 * n + i];
        }
    }
}

void Sweeps::pushToRoots(std::vector<std::array<Rgb, 2>>& rootPush) {
    slotPush.resize(slotNormal.size());
    for (size_t depth = 0; depth + 1 < levelSlotBegin.size(); ++depth) {
        tbb::parallel_for(tbb::blocked_range<size_t>(levelSlotBegin[depth], levelSlotBegin[depth + 1], 16),
                          [&](const tbb::blocked_range<size_t>& range) {
            double y[shCount(kMaxShOrder)];
            for (size_t j = range.begin(); j != range.end(); ++j) {
                const uint32_t c = slotCluster[j], p = h.clusters[c].parent;
                Rgb s, l;
                if (slotParent[j] != kNone) {
                    s = slotPush[slotParent[j]][0];
                    l = slotPush[slotParent[j]][1];
                } else if (p != kNone) {
                    pushFromClusters(p, slotNormal[j], s, l, -1, nullptr, nullptr, y);  // ancestors without slots
                }
                pushFromClusters(c, slotNormal[j], s, l, -1, nullptr, nullptr, y, p);
                slotPush[j] = {s, l};
            }
        });
    }
    rootPush.resize(h.roots.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, h.roots.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
        double y[shCount(kMaxShOrder)];
        for (size_t r = range.begin(); r != range.end(); ++r) {
            const Element& e = h.elements[r];
            if (e.cluster == kNone) continue;
            // The clusters below the first one with slots, then that one's slot.
            const uint32_t slot = rootSlot[r];
            std::array<Rgb, 2>& push = rootPush[r];
            pushFromClusters(e.cluster, e.normal, push[0], push[1], -1, nullptr, nullptr, y,
                             slot != kNone ? slotCluster[slot] : kNone);
            if (slot != kNone) {
                push[0] += slotPush[slot][0];
                push[1] += slotPush[slot][1];
            }
        }
    });
}

void Sweeps::pushToLeaves(bool unit, bool rootsFirst, const std::vector<std::array<Rgb, 2>>& rootPush) {
    const size_t n = size_t(shCount(h.clusterOrder));
    const bool stored = options.gather == GatherMode::StoredIncoming;
    if (!unit) closureAdded.assign(h.leaves.size(), 0.0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, h.leaves.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
        double y[shCount(kMaxShOrder)];
        std::vector<double> gs, gl;  // a glossy leaf's total incident D (surface, lights)
        for (size_t k = range.begin(); k != range.end(); ++k) {
            Element& leaf = h.elements[h.leaves[k]];
            const bool glossyLeaf = !unit && leaf.glossy >= 0;
            size_t gn = 0;
            int gorder = 0;
            if (glossyLeaf) {
                gorder = h.glossyOrder[size_t(leaf.glossy)];
                gn = size_t(shCount(gorder));
                gs.assign(3 * gn, 0.0);
                gl.assign(3 * gn, 0.0);
                for (uint32_t e = h.leaves[k]; e != kNone; e = h.elements[e].parent) {
                    const int32_t slot = h.elements[e].glossy;
                    if (slot < 0) continue;
                    for (size_t i = 0; i < 3 * gn; ++i) {
                        gs[i] += h.glossyIncident[h.glossyOffset[size_t(slot)] + i];
                        gl[i] += h.glossyIncidentLight[h.glossyOffset[size_t(slot)] + i];
                    }
                }
            }
            Rgb exact, surface, light;
            uint32_t root = h.leaves[k];
            for (uint32_t e = h.leaves[k]; e != kNone; e = h.elements[e].parent) {
                exact += h.elements[e].gatheredExact;
                surface += h.elements[e].gatheredSurface;
                light += h.elements[e].gatheredLight;
                root = e;
            }
            const Vec3 nrm = leaf.normal;
            const uint32_t leafCluster = h.elements[root].cluster;
            if (leafCluster != kNone) {
                if (stored) {
                    shEvaluate(h.clusterOrder, nrm, y);
                    for (int ch = 0; ch < 3; ++ch) {
                        double s = 0, sl = 0;
                        const double* D = &h.clusterStored[(size_t(leafCluster) * 3 + size_t(ch)) * n];
                        const double* DL = &h.clusterStoredLight[(size_t(leafCluster) * 3 + size_t(ch)) * n];
                        for (int l = 0; l <= h.clusterOrder; ++l) {
                            const double a = h.clusterTangent[size_t(l)] * ((l & 1) ? -1.0 : 1.0);
                            for (int m = -l; m <= l; ++m) {
                                s += a * y[shIndex(l, m)] * D[shIndex(l, m)];
                                sl += a * y[shIndex(l, m)] * DL[shIndex(l, m)];
                            }
                        }
                        surface[ch] += std::max(0.0, s);
                        light[ch] += std::max(0.0, sl);
                        if (glossyLeaf) {
                            // The stored distribution (base order) is the incident D itself.
                            const size_t m = std::min(gn, n);
                            for (size_t i = 0; i < m; ++i) {
                                gs[size_t(ch) * gn + i] += D[i];
                                gl[size_t(ch) * gn + i] += DL[i];
                            }
                        }
                    }
                } else if (!glossyLeaf && rootsFirst && root < rootPush.size() &&
                           dot(nrm, h.elements[root].normal) >= kSameNormal) {
                    surface += rootPush[root][0];
                    light += rootPush[root][1];
                } else {
                    Rgb s, l;
                    pushFromClusters(leafCluster, nrm, s, l, glossyLeaf ? gorder : -1, gs.data(), gl.data(), y);
                    surface += s;
                    light += l;
                }
            }
            if (unit) {
                // Unit pass: the exact and the approximate form-factor sums, side by side.
                leaf.irradiance = Rgb(exact.r, surface.r, 0);
            } else {
                leaf.irradiance = exact * double(leaf.closureExact) + surface * double(leaf.closure) + light;
                closureAdded[k] = leaf.area * (exact * (double(leaf.closureExact) - 1) + surface * (double(leaf.closure) - 1)).sum();
                if (glossyLeaf) {
                    glossyOutgoing(uint32_t(leaf.glossy), gs.data(), gl.data(), leaf.closure);
                    // A glossy element's radiosity is its exitance: ∫ I dω / A = √(4π) I_00 / A.
                    const size_t o = h.glossyOffset[size_t(leaf.glossy)];
                    for (int ch = 0; ch < 3; ++ch)
                        leaf.radiosity[ch] = std::sqrt(4 * kPi) * h.glossyOut[o + size_t(ch) * gn] / leaf.area;
                } else {
                    leaf.radiosity = leaf.emitted + leaf.rho * leaf.irradiance;
                }
            }
        }
    });
}

void Sweeps::pullElements() {
    // Children were created after their parents, so a reverse sweep is bottom-up.
    for (size_t i = h.elements.size(); i-- > 0;) {
        Element& e = h.elements[i];
        if (e.childCount == 0) continue;
        Rgb b, irr;
        double area = 0;
        for (uint32_t k = 0; k < e.childCount; ++k) {
            const Element& c = h.elements[e.firstChild + k];
            b += c.radiosity * c.area;
            irr += c.irradiance * c.area;
            area += c.area;
        }
        e.radiosity = area > 0 ? b / area : e.emitted;
        e.irradiance = area > 0 ? irr / area : Rgb();
        if (e.glossy >= 0) {
            // A parent's intensity is the sum of its children's (same material and order).
            const size_t n3 = 3 * size_t(shCount(h.glossyOrder[size_t(e.glossy)]));
            double* out = &h.glossyOut[h.glossyOffset[size_t(e.glossy)]];
            std::fill(out, out + n3, 0.0);
            for (uint32_t k = 0; k < e.childCount; ++k) {
                const int32_t cs = h.elements[e.firstChild + k].glossy;
                for (size_t i = 0; i < n3; ++i) out[i] += h.glossyOut[h.glossyOffset[size_t(cs)] + i];
            }
            h.updateClampScale(uint32_t(e.glossy));
        }
    }
}

void Sweeps::glossyOutgoing(uint32_t slot, const double* incidentSurface, const double* incidentLight, float closure) {
    const Element& e = h.elements[h.glossyElement[slot]];
    const GlossyTransfer& transfer = *h.glossyMaterials[e.material].transfer;
    const int order = h.glossyOrder[slot];
    const size_t n = size_t(shCount(order));
    double D[shCount(kMaxShOrder)], I[shCount(kMaxShOrder)];
    double* out = &h.glossyOut[h.glossyOffset[slot]];
    for (int ch = 0; ch < 3; ++ch) {
        for (size_t i = 0; i < n; ++i) D[i] = incidentSurface[size_t(ch) * n + i] * double(closure) + incidentLight[size_t(ch) * n + i];
        transfer.apply(ch, *h.frames[h.glossyFrame[slot]], e.area, D, I);
        double* o = out + size_t(ch) * n;
        for (size_t i = 0; i < n; ++i) o[i] = I[i];
        shAddTangentSphere(order, e.normal, e.emitted[ch] * e.area * kInvPi, o);
    }
    h.updateClampScale(slot);
}

void Sweeps::buildNormalSlots() {
    // A cluster's distinct normals (to within kSameNormal) are merged from its children's,
    // bottom-up; it gets slots if it has fewer of them than roots below it (the push then
    // sums its links fewer times), and at most kMaxSlots (curved surfaces have as many
    // normals as faces: such a cluster and the ones above it are walked per root as before).
    constexpr size_t kMaxSlots = 32;
    slotNormal.clear();
    slotCluster.clear();
    slotParent.clear();
    std::vector<std::vector<Vec3>> normals(h.clusters.size());
    std::vector<uint8_t> tooMany(h.clusters.size(), 0);
    std::vector<uint32_t> slotBegin(h.clusters.size(), kNone);
    auto find = [](const std::vector<Vec3>& list, const Vec3& n) {
        for (size_t k = 0; k < list.size(); ++k)
            if (dot(list[k], n) >= kSameNormal) return uint32_t(k);
        return kNone;
    };
    // Slots are appended deepest level first; levelEnd[d] is where level d's end.
    std::vector<uint32_t> levelEnd(h.clusterLevels.size(), 0);
    for (size_t depth = h.clusterLevels.size(); depth-- > 0;) {
        for (const uint32_t ci : h.clusterLevels[depth]) {
            const Cluster& c = h.clusters[ci];
            std::vector<Vec3>& list = normals[ci];
            auto merge = [&](const Vec3& n) {
                if (find(list, n) == kNone) list.push_back(n);
                if (list.size() > kMaxSlots) tooMany[ci] = 1;
            };
            for (uint32_t k = 0; k < c.childCount && !tooMany[ci]; ++k) {
                const NodeRef child = h.clusterChildren[c.firstChild + k];
                if (refKind(child) == NodeKind::Element) {
                    merge(h.elements[refIndex(child)].normal);
                    continue;
                }
                const uint32_t cc = refIndex(child);
                if (tooMany[cc]) tooMany[ci] = 1;
                for (size_t j = 0; j < normals[cc].size() && !tooMany[ci]; ++j) merge(normals[cc][j]);
            }
            if (!tooMany[ci] && list.size() < size_t(c.rootEnd - c.rootBegin)) {
                slotBegin[ci] = uint32_t(slotNormal.size());
                for (const Vec3& n : list) {
                    slotNormal.push_back(n);
                    slotCluster.push_back(ci);
                    slotParent.push_back(kNone);
                }
            }
            // The children's lists are not needed any more; their slots get this cluster's.
            for (uint32_t k = 0; k < c.childCount; ++k) {
                const NodeRef child = h.clusterChildren[c.firstChild + k];
                if (refKind(child) != NodeKind::Cluster) continue;
                const uint32_t cc = refIndex(child);
                if (slotBegin[cc] != kNone && slotBegin[ci] != kNone)
                    for (size_t j = 0; j < normals[cc].size(); ++j)
                        slotParent[slotBegin[cc] + j] = slotBegin[ci] + find(list, normals[cc][j]);
                std::vector<Vec3>().swap(normals[cc]);
            }
            if (tooMany[ci]) std::vector<Vec3>().swap(list);
        }
        levelEnd[depth] = uint32_t(slotNormal.size());
    }
    // Each root's first cluster with slots, and its slot there.
    rootSlot.assign(h.roots.size(), kNone);
    for (size_t r = 0; r < h.roots.size(); ++r) {
        const Element& e = h.elements[h.roots[r]];
        uint32_t c = e.cluster;
        while (c != kNone && slotBegin[c] == kNone) c = h.clusters[c].parent;
        if (c == kNone) continue;
        for (uint32_t j = slotBegin[c]; j < slotNormal.size() && slotCluster[j] == c; ++j)
            if (dot(slotNormal[j], e.normal) >= kSameNormal) {
                rootSlot[r] = j;
                break;
            }
    }
    // Renumber the slots level by level, level 0 first (the order the push runs them in).
    const size_t count = slotNormal.size();
    std::vector<uint32_t> renumber(count);
    levelSlotBegin.assign(h.clusterLevels.size() + 1, 0);
    size_t at = 0;
    for (size_t d = 0; d < h.clusterLevels.size(); ++d) {
        const uint32_t begin = d + 1 < h.clusterLevels.size() ? levelEnd[d + 1] : 0;
        levelSlotBegin[d] = uint32_t(at);
        for (uint32_t j = begin; j < levelEnd[d]; ++j) renumber[j] = uint32_t(at++);
    }
    levelSlotBegin[h.clusterLevels.size()] = uint32_t(at);
    std::vector<Vec3> slotNormals(count);
    std::vector<uint32_t> owners(count), parents(count);
    for (size_t j = 0; j < count; ++j) {
        slotNormals[renumber[j]] = slotNormal[j];
        owners[renumber[j]] = slotCluster[j];
        parents[renumber[j]] = slotParent[j] == kNone ? kNone : renumber[slotParent[j]];
    }
    slotNormal.swap(slotNormals);
    slotCluster.swap(owners);
    slotParent.swap(parents);
    for (uint32_t& s : rootSlot)
        if (s != kNone) s = renumber[s];
}

void Sweeps::pullClusters(bool unit) {
    (void)unit;
    std::fill(h.clusterIntensity.begin(), h.clusterIntensity.end(), 0.0);
    std::fill(h.clusterImax.begin(), h.clusterImax.end(), 0.0);
    // Bottom-up, one tree level at a time: the clusters of a level are independent (each
    // writes only its own distribution, from children one level down), so a level is one
    // parallel loop and the sums keep their order whatever the thread count.
    for (size_t depth = h.clusterLevels.size(); depth-- > 0;) {
        const std::vector<uint32_t>& level = h.clusterLevels[depth];
        tbb::parallel_for(tbb::blocked_range<size_t>(0, level.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
            for (size_t k = range.begin(); k != range.end(); ++k) pullCluster(level[k]);
        });
    }
}

void Sweeps::pullCluster(uint32_t ci) {
    double y[shCount(kMaxShOrder)];
    {
        const Cluster& c = h.clusters[ci];
        const size_t n = size_t(shCount(h.clusterIntensityOrder[ci]));
        double* I = &h.clusterIntensity[h.clusterIntensityOffset[ci]];
        double* M = &h.clusterImax[ci * 3];
        for (uint32_t k = 0; k < c.childCount; ++k) {
            const NodeRef child = h.clusterChildren[c.firstChild + k];
            if (refKind(child) == NodeKind::Cluster) {
                // Orders nest (index l(l+1)+m): a lower-order child fills the first entries.
                const size_t cc = refIndex(child);
                const size_t nc = size_t(shCount(h.clusterIntensityOrder[cc]));
                const double* Ic = &h.clusterIntensity[h.clusterIntensityOffset[cc]];
                for (int ch = 0; ch < 3; ++ch)
                    for (size_t i = 0; i < nc; ++i) I[size_t(ch) * n + i] += Ic[size_t(ch) * nc + i];
                for (int ch = 0; ch < 3; ++ch) M[ch] += h.clusterImax[cc * 3 + size_t(ch)];
                continue;
            }
            const Element& e = h.elements[refIndex(child)];
            if (e.glossy >= 0) {
                const size_t slot = size_t(e.glossy);
                const size_t ng = size_t(shCount(h.glossyOrder[slot]));
                for (int ch = 0; ch < 3; ++ch)
                    for (size_t i = 0; i < std::min(ng, n); ++i)
                        I[size_t(ch) * n + i] += h.glossyOut[h.glossyOffset[slot] + size_t(ch) * ng + i];
                const Rgb b = h.intensityBound(child);
                for (int ch = 0; ch < 3; ++ch) M[ch] += b[ch];
                continue;
            }
            // A diffuse element of area A and radiosity B: I(ω) = (B A/π) T_n(ω), kept at
            // the base order (diffuse content pays nothing extra in glossy clusters).
            shEvaluate(h.clusterOrder, e.normal, y);
            for (int ch = 0; ch < 3; ++ch) {
                const double g = e.radiosity[ch] * e.area * kInvPi;
                M[ch] += g;
                if (g == 0) continue;
                double* Ic = I + size_t(ch) * n;
                for (int l = 0; l <= h.clusterOrder; ++l) {
                    const double a = g * h.clusterTangent[size_t(l)];
                    for (int m = -l; m <= l; ++m) Ic[shIndex(l, m)] += a * y[shIndex(l, m)];
                }
            }
        }
    }
}

}  // namespace dirclust::detail
