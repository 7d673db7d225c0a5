// Lightmap charts (coplanar regions grown within a normal cone, checked for overlap in their
// plane) and skyline packing of rectangles. See charts.h.
#include "dirclust/io/charts.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <numeric>
#include <string>
#include <utility>

#include "dirclust/error.h"

namespace dirclust::io {

namespace {

constexpr uint32_t kNone = UINT32_MAX;

// Faces within this angle of a region's first face, with their corners on its plane (within
// kCoplanarDistance of the object's extent), form one coplanar region, as lightmap.h's
// generated charts are defined.
constexpr double kCoplanarAngle = 1e-3;
constexpr double kCoplanarDistance = 1e-6;

// Overlap tolerance, relative to a chart's extent: projected triangles whose interiors
// overlap by less than this are apart (shared edges and corners round to about 1e-16).
constexpr double kOverlapTolerance = 1e-9;

// Growing a chart rescans its members' cone test when its mean normal has moved this
// fraction of the cone since the last scan (see Grower::State).
constexpr double kMarginFraction = 0.1;

// Weight of the distance from the seed against the normal's deviation in the cost of a
// region for a chart being regrown (both relative to their scales: the chart's radius, the
// cone), so that charts stay compact where the surface is flat.
constexpr double kCompactness = 0.6;

// A queued candidate is tried when its cost has not risen by more than this since it was
// queued (costs are relative to the cone), else requeued: the order is flattest-first to
// this precision, and most candidates are popped once.
constexpr double kRequeueCost = 0.02;

double angleBetween(const Vec3& a, const Vec3& b) {  // both unit
    return std::acos(std::clamp(dot(a, b), -1.0, 1.0));
}

// The face's area vector (area times unit normal), quads as v0v1v2 + v0v2v3, as faceArea
// and faceNormal compute it.
Vec3 areaVector(const Object& obj, const Face& face) {
    const Vec3& p0 = obj.positions[face.v[0]];
    Vec3 a = cross(obj.positions[face.v[1]] - p0, obj.positions[face.v[2]] - p0) * 0.5;
    if (face.count == 4) a += cross(obj.positions[face.v[2]] - p0, obj.positions[face.v[3]] - p0) * 0.5;
    return a;
}

// Compressed rows: row r holds items[start[r] .. start[r + 1]).
struct Rows {
    std::vector<uint32_t> start{0}, items;
    const uint32_t* begin(size_t r) const { return items.data() + start[r]; }
    const uint32_t* end(size_t r) const { return items.data() + start[r + 1]; }
};

// Rows from (row, item) pairs: rows 0..rows-1, items of a row ascending and distinct.
Rows rowsFromPairs(const std::vector<std::pair<uint32_t, uint32_t>>& pairs, size_t rows) {
    std::vector<uint32_t> start(rows + 1, 0), items(pairs.size());
    for (const auto& p : pairs) ++start[p.first + 1];
    for (size_t r = 0; r < rows; ++r) start[r + 1] += start[r];
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (const auto& p : pairs) items[fill[p.first]++] = p.second;
    Rows out;
    out.start.assign(1, 0);
    out.items.reserve(items.size());
    for (size_t r = 0; r < rows; ++r) {
        std::sort(items.begin() + start[r], items.begin() + start[r + 1]);
        const auto end = std::unique(items.begin() + start[r], items.begin() + start[r + 1]);
        out.items.insert(out.items.end(), items.begin() + start[r], end);
        out.start.push_back(uint32_t(out.items.size()));
    }
    return out;
}

// Welded index of every position: equal coordinates (compared as numbers, so -0 == 0) share
// one; positions with a non-finite coordinate are never welded.
std::vector<uint32_t> weldPositions(const std::vector<Vec3>& positions) {
    std::vector<uint32_t> order;
    order.reserve(positions.size());
    for (uint32_t i = 0; i < positions.size(); ++i)
        if (isFinite(positions[i])) order.push_back(i);
    auto less = [&](uint32_t a, uint32_t b) {
        const Vec3 &p = positions[a], &q = positions[b];
        if (p.x != q.x) return p.x < q.x;
        if (p.y != q.y) return p.y < q.y;
        if (p.z != q.z) return p.z < q.z;
        return a < b;
    };
    std::sort(order.begin(), order.end(), less);
    std::vector<uint32_t> welded(positions.size(), kNone);
    uint32_t next = 0;
    for (size_t i = 0; i < order.size(); ++i) {
        if (i > 0 && !(positions[order[i]] == positions[order[i - 1]])) ++next;
        welded[order[i]] = next;
    }
    if (!order.empty()) ++next;
    for (uint32_t& w : welded)
        if (w == kNone) w = next++;
    return welded;
}

// Faces, their coplanar regions and the regions' adjacency over welded edges.
struct Regions {
    std::vector<Vec3> faceNormal;  // unit; zero for faces in no region
    std::vector<uint32_t> of;      // per face: its region, kNone for faces with no normal
    Rows faces;                    // per region: its faces, ascending
    std::vector<Vec3> areaVec;     // per region: sum of its faces' area vectors
    std::vector<double> area;      // per region: sum of its faces' areas
    std::vector<Vec3> normal;      // per region: normalize(areaVec)
    std::vector<double> spread;    // per region: largest angle of a face normal from `normal`
    std::vector<double> cosSpread, sinSpread;
    std::vector<Vec3> centroid;    // per region: area-weighted mean of its faces' centroids
    Rows adjacent;                 // per region: regions sharing a welded edge with it
    size_t size() const { return area.size(); }
};

Regions makeRegions(const Object& obj) {
    const size_t nf = obj.faces.size();
    Regions r;
    std::vector<Vec3> faceArea(nf);
    r.faceNormal.assign(nf, Vec3{});
    std::vector<char> valid(nf, 0);
    for (size_t f = 0; f < nf; ++f) {
        faceArea[f] = areaVector(obj, obj.faces[f]);
        const Vec3 n = normalize(faceArea[f]);
        if (isFinite(n) && lengthSquared(n) > 0) {
            r.faceNormal[f] = n;
            valid[f] = 1;
        }
    }
    const std::vector<uint32_t> welded = weldPositions(obj.positions);
    Bounds3 box;
    for (const Vec3& p : obj.positions)
        if (isFinite(p)) box.extend(p);
    const double extent = box.empty() ? 1.0 : std::max(box.diagonal(), 1e-300);

    // Faces sharing a welded edge (every pair of the faces on an edge, as makeCharts joins
    // them; non-manifold edges join all their faces). Edge uses are bucketed by their lower
    // welded corner, then sorted by the other corner and face inside the bucket.
    const uint32_t weldedCount = welded.empty() ? 0 : *std::max_element(welded.begin(), welded.end()) + 1;
    std::vector<uint32_t> bucket(size_t(weldedCount) + 1, 0);
    auto forEachEdge = [&](auto&& visit) {
        for (uint32_t f = 0; f < nf; ++f) {
            if (!valid[f]) continue;
            const Face& face = obj.faces[f];
            for (int k = 0; k < face.count; ++k) {
                const uint32_t a = welded[face.v[k]], b = welded[face.v[(k + 1) % face.count]];
                if (a != b) visit(std::min(a, b), std::max(a, b), f);
            }
        }
    };
    forEachEdge([&](uint32_t a, uint32_t, uint32_t) { ++bucket[a + 1]; });
    for (size_t i = 0; i < weldedCount; ++i) bucket[i + 1] += bucket[i];
    std::vector<std::pair<uint32_t, uint32_t>> uses(bucket.back());  // (other corner, face)
    {
        std::vector<uint32_t> fill(bucket.begin(), bucket.end() - 1);
        forEachEdge([&](uint32_t a, uint32_t b, uint32_t f) { uses[fill[a]++] = {b, f}; });
    }
    std::vector<std::pair<uint32_t, uint32_t>> facePairs;
    facePairs.reserve(uses.size() * 2);
    for (size_t a = 0; a < weldedCount; ++a) {
        std::sort(uses.begin() + bucket[a], uses.begin() + bucket[a + 1]);
        for (size_t i = bucket[a], j; i < bucket[a + 1]; i = j) {
            for (j = i + 1; j < bucket[a + 1] && uses[j].first == uses[i].first; ++j) {
            }
            for (size_t p = i; p < j; ++p)
                for (size_t q = p + 1; q < j; ++q)
                    if (uses[p].second != uses[q].second) {
                        facePairs.emplace_back(uses[p].second, uses[q].second);
                        facePairs.emplace_back(uses[q].second, uses[p].second);
                    }
        }
    }
    const Rows faceAdjacent = rowsFromPairs(facePairs, nf);

    // Coplanar regions, grown breadth-first from the lowest-numbered free face; the test is
    // against that first face (not the neighbour), so curvature cannot accumulate along a
    // finely tessellated surface.
    r.of.assign(nf, kNone);
    const double cosCoplanar = std::cos(kCoplanarAngle);
    std::vector<uint32_t> queue;
    std::vector<uint32_t> members;
    for (uint32_t seed = 0; seed < nf; ++seed) {
        if (!valid[seed] || r.of[seed] != kNone) continue;
        const uint32_t region = uint32_t(r.area.size());
        const Vec3 n = r.faceNormal[seed];
        const Vec3 p0 = obj.positions[obj.faces[seed].v[0]];
        members.clear();
        queue.assign(1, seed);
        r.of[seed] = region;
        for (size_t qi = 0; qi < queue.size(); ++qi) {
            const uint32_t f = queue[qi];
            members.push_back(f);
            for (const uint32_t* g = faceAdjacent.begin(f); g != faceAdjacent.end(f); ++g) {
                if (r.of[*g] != kNone || dot(r.faceNormal[*g], n) < cosCoplanar) continue;
                const Face& face = obj.faces[*g];
                bool onPlane = true;
                for (int k = 0; k < face.count && onPlane; ++k)
                    onPlane = std::abs(dot(obj.positions[face.v[k]] - p0, n)) < kCoplanarDistance * extent;
                if (!onPlane) continue;
                r.of[*g] = region;
                queue.push_back(*g);
            }
        }
        std::sort(members.begin(), members.end());
        Vec3 sum;
        double area = 0;
        Vec3 centroid;
        for (uint32_t f : members) {
            sum += faceArea[f];
            const double a = length(faceArea[f]);
            area += a;
            const Face& face = obj.faces[f];
            Vec3 c;
            for (int k = 0; k < face.count; ++k) c += obj.positions[face.v[k]];
            centroid += c * (a / face.count);
        }
        const Vec3 mean = normalize(sum);
        double spread = 0;
        for (uint32_t f : members) spread = std::max(spread, angleBetween(r.faceNormal[f], mean));
        r.faces.items.insert(r.faces.items.end(), members.begin(), members.end());
        r.faces.start.push_back(uint32_t(r.faces.items.size()));
        r.areaVec.push_back(sum);
        r.area.push_back(area);
        r.normal.push_back(mean);
        r.spread.push_back(spread);
        r.cosSpread.push_back(std::cos(spread));
        r.sinSpread.push_back(std::sin(spread));
        r.centroid.push_back(area > 0 ? centroid / area : obj.positions[obj.faces[members[0]].v[0]]);
    }
    std::vector<std::pair<uint32_t, uint32_t>> regionPairs;
    for (uint32_t f = 0; f < nf; ++f)
        for (const uint32_t* g = faceAdjacent.begin(f); g != faceAdjacent.end(f); ++g)
            if (r.of[f] != r.of[*g]) regionPairs.emplace_back(r.of[f], r.of[*g]);
    r.adjacent = rowsFromPairs(regionPairs, r.size());
    return r;
}

// Region growing: partitions sets of regions into edge-connected charts whose regions stay
// within a cone around the chart's area-weighted mean normal (a region counts with its
// spread, so every face is inside the cone). Candidates are tried cheapest first; the cost
// is the angle to the chart's current normal, plus (when regrowing) the distance from the
// chart's seed.
class Grower {
public:
    explicit Grower(const Regions& regions)
        : m_r(regions), m_inSet(regions.size(), 0), m_taken(regions.size(), 0),
          m_queued(regions.size(), 0), m_turnedAway(regions.size(), 0),
          m_cosWithin(regions.size()), m_cosSafe(regions.size()) {}

    // Charts (lists of regions, in growing order) covering `set` within `cone` radians,
    // grown one after the other. Seeds: the regions the previous chart turned away, oldest
    // first (so that charts tile outward and leave few slivers), else the largest free
    // region.
    std::vector<std::vector<uint32_t>> grow(const std::vector<uint32_t>& set, double cone) {
        begin(set, cone);
        std::vector<std::vector<uint32_t>> charts;
        growRest(set, charts);
        return charts;
    }

    // Charts covering `set`, grown all at once from one seed per chart of `previous` (its
    // region nearest the chart's mean normal and centroid), each free region going to the
    // chart that reaches it cheapest; regions no chart takes are grown as by grow(). This
    // is a Lloyd step: charts become compact cells around their seeds, and the slivers the
    // sequential growth leaves between saturated charts are absorbed.
    std::vector<std::vector<uint32_t>> regrow(const std::vector<uint32_t>& set, double cone,
                                              const std::vector<std::vector<uint32_t>>& previous) {
        begin(set, cone);
        std::vector<State> states(previous.size());
        for (size_t c = 0; c < previous.size(); ++c) {
            double area = 0;
            for (uint32_t g : previous[c]) area += m_r.area[g];
            const uint32_t seed = centralRegion(previous[c]);
            states[c].origin = m_r.centroid[seed];
            states[c].invRadius2 = area > 0 ? kCompactness * kPi / area : 0;
            start(states[c], seed);
        }
        run(states, nullptr);
        std::vector<std::vector<uint32_t>> charts;
        for (State& st : states) charts.push_back(std::move(st.members));
        growRest(set, charts);
        return charts;
    }

    // Two or more charts covering `set` (an edge-connected set of at least two regions):
    // grown at once from two regions far apart (the last reached by a breadth-first walk
    // from the set's first region, and the last reached from that one), each with the
    // compactness of a chart of half the set's area; regions neither takes are grown as by
    // grow(). Splits a chart that folds over itself where it is longest.
    std::vector<std::vector<uint32_t>> split(const std::vector<uint32_t>& set, double cone) {
        begin(set, cone);
        auto farthest = [&](uint32_t from) {
            const uint32_t stamp = ++m_stamps;
            std::vector<uint32_t> queue{from};
            m_taken[from] = stamp;
            for (size_t i = 0; i < queue.size(); ++i)
                for (const uint32_t* h = m_r.adjacent.begin(queue[i]); h != m_r.adjacent.end(queue[i]); ++h)
                    if (m_inSet[*h] == m_stamp && m_taken[*h] != stamp) {
                        m_taken[*h] = stamp;
                        queue.push_back(*h);
                    }
            return queue.back();
        };
        const uint32_t a = farthest(set[0]);
        uint32_t b = farthest(a);
        if (b == a) b = set[0] == a ? set[1] : set[0];  // only if `set` were not connected
        begin(set, cone);  // a fresh stamp: nothing taken
        double area = 0;
        for (uint32_t g : set) area += m_r.area[g];
        std::vector<State> states(2);
        for (int k = 0; k < 2; ++k) {
            const uint32_t seed = k == 0 ? a : b;
            states[k].origin = m_r.centroid[seed];
            states[k].invRadius2 = area > 0 ? kCompactness * kPi / (area / 2) : 0;
            start(states[k], seed);
        }
        run(states, nullptr);
        std::vector<std::vector<uint32_t>> charts;
        for (State& st : states) charts.push_back(std::move(st.members));
        growRest(set, charts);
        return charts;
    }

private:
    // A chart being grown. Members whose deviation (angle to `checked` plus spread) is at
    // most cone - margin stay in the cone of any mean within `margin` of `checked`; only
    // the others (`critical`) are tested against each new mean, and all members once the
    // mean has moved further (then `checked` becomes the new mean).
    struct State {
        uint32_t id = 0;
        std::vector<uint32_t> members, critical;
        Vec3 sum, n, checked;
        Vec3 origin;            // the seed's centroid
        double invRadius2 = 0;  // weight of the squared distance from `origin` in the cost
    };

    struct Candidate {
        double key;  // the cost when queued
        uint32_t region, chart;
        bool operator>(const Candidate& o) const {
            return key != o.key ? key > o.key : (region != o.region ? region > o.region : chart > o.chart);
        }
    };

    void begin(const std::vector<uint32_t>& set, double cone) {
        m_stamp = ++m_stamps;
        for (uint32_t g : set) m_inSet[g] = m_stamp;
        // Dot-product thresholds of the cone tests (cos 2 when a region's spread alone
        // exceeds the angle: it fits no chart but its own).
        const double margin = kMarginFraction * cone;
        m_cosMargin = std::cos(margin);
        m_angleScale = 1 - std::cos(cone);
        const double cw = std::cos(cone), sw = std::sin(cone);
        const double cs = std::cos(cone - margin), ss = std::sin(cone - margin);
        for (uint32_t g : set) {
            // cos(a - spread) by the angle-difference identity, without a cosine per region.
            const double c = m_r.cosSpread[g], s = m_r.sinSpread[g];
            m_cosWithin[g] = cone >= m_r.spread[g] ? cw * c + sw * s : 2;
            m_cosSafe[g] = cone - margin >= m_r.spread[g] ? cs * c + ss * s : 2;
        }
    }

    void start(State& st, uint32_t seed) {
        st.id = ++m_chartId;
        m_taken[seed] = m_stamp;
        st.members.assign(1, seed);
        st.sum = m_r.areaVec[seed];
        st.n = st.checked = m_r.normal[seed];
        st.critical.clear();
        if (!(dot(m_r.normal[seed], st.checked) >= m_cosSafe[seed])) st.critical.push_back(seed);
    }

    double cost(const State& st, uint32_t g) const {
        return (1 - dot(m_r.normal[g], st.n)) / m_angleScale +
               lengthSquared(m_r.centroid[g] - st.origin) * st.invRadius2;
    }

    // Adds region g to the chart when every member stays in the cone of the new mean.
    bool tryAdd(State& st, uint32_t g) {
        const Vec3 s = st.sum + m_r.areaVec[g];
        const Vec3 m = normalize(s);
        bool fits = dot(m_r.normal[g], m) >= m_cosWithin[g];
        if (fits && dot(m, st.checked) >= m_cosMargin) {
            for (size_t i = 0; i < st.critical.size() && fits; ++i)
                fits = dot(m_r.normal[st.critical[i]], m) >= m_cosWithin[st.critical[i]];
        } else if (fits) {
            m_rescanned.clear();
            for (size_t i = 0; i < st.members.size() && fits; ++i) {
                const uint32_t h = st.members[i];
                const double d = dot(m_r.normal[h], m);
                fits = d >= m_cosWithin[h];
                if (!(d >= m_cosSafe[h])) m_rescanned.push_back(h);
            }
            if (fits) {
                st.checked = m;
                st.critical.swap(m_rescanned);
            }
        }
        if (!fits) return false;
        if (!(dot(m_r.normal[g], st.checked) >= m_cosSafe[g])) st.critical.push_back(g);
        m_taken[g] = m_stamp;
        st.members.push_back(g);
        st.sum = s;
        st.n = m;
        return true;
    }

    // Grows the charts from their members until no free region fits any of them. A free
    // neighbour is queued once per chart at a time; a region a chart turned away is queued
    // again when another neighbour joins that chart (its normal has moved since), so that
    // charts leave no holes. Candidates whose cost rose noticeably since they were queued
    // go back into the queue at their current cost. Regions turned away are appended to
    // `turnedAway` (once per chart) when given.
    void run(std::vector<State>& states, std::deque<uint32_t>* turnedAway) {
        m_queue.clear();
        auto push = [&](uint32_t c, uint32_t g) {
            for (const uint32_t* h = m_r.adjacent.begin(g); h != m_r.adjacent.end(g); ++h)
                if (m_inSet[*h] == m_stamp && m_taken[*h] != m_stamp && m_queued[*h] != states[c].id) {
                    m_queued[*h] = states[c].id;
                    m_queue.push_back({cost(states[c], *h), *h, c});
                    std::push_heap(m_queue.begin(), m_queue.end(), std::greater<Candidate>());
                }
        };
        for (uint32_t c = 0; c < states.size(); ++c)
            for (uint32_t g : states[c].members) push(c, g);
        while (!m_queue.empty()) {
            std::pop_heap(m_queue.begin(), m_queue.end(), std::greater<Candidate>());
            const Candidate cand = m_queue.back();
            m_queue.pop_back();
            State& st = states[cand.chart];
            if (m_taken[cand.region] == m_stamp) continue;
            const double current = cost(st, cand.region);
            if (current > cand.key + kRequeueCost) {
                m_queue.push_back({current, cand.region, cand.chart});
                std::push_heap(m_queue.begin(), m_queue.end(), std::greater<Candidate>());
                continue;
            }
            if (m_queued[cand.region] == st.id) m_queued[cand.region] = 0;
            if (tryAdd(st, cand.region)) {
                push(cand.chart, cand.region);
            } else if (turnedAway && m_turnedAway[cand.region] != st.id) {
                m_turnedAway[cand.region] = st.id;
                turnedAway->push_back(cand.region);
            }
        }
    }

    // Grows the regions of the set still free into charts appended to `charts`.
    void growRest(const std::vector<uint32_t>& set, std::vector<std::vector<uint32_t>>& charts) {
        std::vector<uint32_t> bySize;
        for (uint32_t g : set)
            if (m_taken[g] != m_stamp) bySize.push_back(g);
        std::sort(bySize.begin(), bySize.end(), [&](uint32_t a, uint32_t b) {
            return m_r.area[a] != m_r.area[b] ? m_r.area[a] > m_r.area[b] : a < b;
        });
        std::deque<uint32_t> frontier;
        size_t next = 0;
        auto takeSeed = [&]() -> uint32_t {
            for (; !frontier.empty(); frontier.pop_front())
                if (m_taken[frontier.front()] != m_stamp) return frontier.front();
            for (; next < bySize.size(); ++next)
                if (m_taken[bySize[next]] != m_stamp) return bySize[next];
            return kNone;
        };
        std::vector<State> one(1);
        for (uint32_t seed = takeSeed(); seed != kNone; seed = takeSeed()) {
            start(one[0], seed);
            run(one, &frontier);
            charts.push_back(std::move(one[0].members));
        }
    }

    // The member of a chart nearest its mean normal and its centroid (each distance
    // relative to its scale: the cone, and the radius of a disc of the chart's area).
    uint32_t centralRegion(const std::vector<uint32_t>& chart) const {
        Vec3 sum, centroid;
        double area = 0;
        for (uint32_t g : chart) {
            sum += m_r.areaVec[g];
            centroid += m_r.centroid[g] * m_r.area[g];
            area += m_r.area[g];
        }
        const Vec3 n = normalize(sum);
        centroid = centroid / area;
        const double areaScale = area / kPi;
        uint32_t best = chart[0];
        double bestScore = std::numeric_limits<double>::infinity();
        for (uint32_t g : chart) {
            const double score = (1 - dot(m_r.normal[g], n)) / m_angleScale +
                                 lengthSquared(m_r.centroid[g] - centroid) / areaScale;
            if (score < bestScore || (score == bestScore && g < best)) {
                bestScore = score;
                best = g;
            }
        }
        return best;
    }

    const Regions& m_r;
    // Stamps: m_inSet of the current set, m_taken of the set's charts; m_queued and
    // m_turnedAway hold the id of the chart the region was last queued for / turned away by.
    std::vector<uint32_t> m_inSet, m_taken, m_queued, m_turnedAway;
    std::vector<double> m_cosWithin, m_cosSafe;  // per region, for the current set and cone
    std::vector<uint32_t> m_rescanned;
    std::vector<Candidate> m_queue;  // a min-heap
    double m_cosMargin = 1, m_angleScale = 1;
    uint32_t m_stamps = 0, m_stamp = 0, m_chartId = 0;
};

// Whether every region of `a` and `b` is in the cone around normalize(sum); cosWithin[g] is
// the cosine of the cone less g's spread.
bool fitsCone(const Regions& r, const std::vector<double>& cosWithin, const std::vector<uint32_t>& a,
              const std::vector<uint32_t>& b, const Vec3& sum) {
    const Vec3 m = normalize(sum);
    for (const auto* list : {&a, &b})
        for (uint32_t g : *list)
            if (!(dot(r.normal[g], m) >= cosWithin[g])) return false;
    return true;
}

// Merges charts smaller than `threshold` (area) into the edge-adjacent chart they share the
// most region adjacencies with, when the merged chart still fits the cone; smallest first.
// Emptied charts are removed.
void mergeSmall(const Regions& r, std::vector<std::vector<uint32_t>>& charts, double threshold,
                const std::vector<double>& cosWithin) {
    std::vector<uint32_t> chartOf(r.size(), kNone);
    std::vector<Vec3> sum(charts.size());
    std::vector<double> area(charts.size(), 0);
    for (uint32_t c = 0; c < charts.size(); ++c)
        for (uint32_t g : charts[c]) {
            chartOf[g] = c;
            sum[c] += r.areaVec[g];
            area[c] += r.area[g];
        }
    std::vector<uint32_t> order(charts.size());
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(),
              [&](uint32_t a, uint32_t b) { return area[a] != area[b] ? area[a] < area[b] : a < b; });
    std::vector<uint32_t> near;
    std::vector<std::pair<size_t, uint32_t>> candidates;  // (shared adjacencies, chart)
    for (uint32_t c : order) {
        if (charts[c].empty() || area[c] >= threshold) continue;
        near.clear();
        for (uint32_t g : charts[c])
            for (const uint32_t* h = r.adjacent.begin(g); h != r.adjacent.end(g); ++h)
                if (chartOf[*h] != c && chartOf[*h] != kNone) near.push_back(chartOf[*h]);
        std::sort(near.begin(), near.end());
        candidates.clear();
        for (size_t i = 0, j; i < near.size(); i = j) {
            for (j = i; j < near.size() && near[j] == near[i]; ++j) {
            }
            candidates.emplace_back(j - i, near[i]);
        }
        std::sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) {
            return a.first != b.first ? a.first > b.first : a.second < b.second;
        });
        for (const auto& [shared, d] : candidates) {
            if (!fitsCone(r, cosWithin, charts[c], charts[d], sum[c] + sum[d])) continue;
            for (uint32_t g : charts[c]) chartOf[g] = d;
            charts[d].insert(charts[d].end(), charts[c].begin(), charts[c].end());
            charts[c].clear();
            sum[d] += sum[c];
            area[d] += area[c];
            break;
        }
    }
    charts.erase(std::remove_if(charts.begin(), charts.end(), [](const auto& c) { return c.empty(); }),
                 charts.end());
}

struct Vec2d {
    double x, y;
};
inline double cross2(const Vec2d& o, const Vec2d& a, const Vec2d& b) {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

// Whether the interiors of two triangles overlap by more than `tol` (a length): separating
// axis test on the six edge normals, which decides it for convex polygons.
bool trianglesOverlap(const Vec2d* a, const Vec2d* b, double tol) {
    for (const Vec2d* t : {a, b})
        for (int k = 0; k < 3; ++k) {
            const double ax = -(t[(k + 1) % 3].y - t[k].y), ay = t[(k + 1) % 3].x - t[k].x;
            double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
            for (int i = 0; i < 3; ++i) {
                const double pa = ax * a[i].x + ay * a[i].y, pb = ax * b[i].x + ay * b[i].y;
                amin = std::min(amin, pa);
                amax = std::max(amax, pa);
                bmin = std::min(bmin, pb);
                bmax = std::max(bmax, pb);
            }
            // The axis is not normalised: its projections are distances times its length.
            const double slack = tol * std::sqrt(ax * ax + ay * ay);
            if (amax <= bmin + slack || bmax <= amin + slack) return false;
        }
    return true;
}

// Whether any two of the triangles overlap. Triangles go into a uniform grid of about one
// cell per triangle by their bounding boxes; a pair is tested in the first cell both cover.
bool anyOverlap(const std::vector<std::array<Vec2d, 3>>& tris) {
    const size_t n = tris.size();
    if (n < 2) return false;
    struct Box {
        double x0, y0, x1, y1;
    };
    std::vector<Box> box(n);
    Box all{1e300, 1e300, -1e300, -1e300};
    for (size_t i = 0; i < n; ++i) {
        Box& b = box[i];
        b = {tris[i][0].x, tris[i][0].y, tris[i][0].x, tris[i][0].y};
        for (int k = 1; k < 3; ++k) {
            b.x0 = std::min(b.x0, tris[i][k].x);
            b.y0 = std::min(b.y0, tris[i][k].y);
            b.x1 = std::max(b.x1, tris[i][k].x);
            b.y1 = std::max(b.y1, tris[i][k].y);
        }
        all = {std::min(all.x0, b.x0), std::min(all.y0, b.y0), std::max(all.x1, b.x1),
               std::max(all.y1, b.y1)};
    }
    const double w = all.x1 - all.x0, h = all.y1 - all.y0;
    const double tol = kOverlapTolerance * std::max(w, h);
    const double cell = std::max(std::sqrt(w * h / double(n)), std::max(w, h) / 1024);
    if (!(cell > 0)) return false;  // all triangles degenerate to one point
    const int nx = std::clamp(int(w / cell) + 1, 1, 1024), ny = std::clamp(int(h / cell) + 1, 1, 1024);
    auto cellX = [&](double x) { return std::clamp(int((x - all.x0) / cell), 0, nx - 1); };
    auto cellY = [&](double y) { return std::clamp(int((y - all.y0) / cell), 0, ny - 1); };
    std::vector<std::array<int, 4>> range(n);
    std::vector<uint32_t> start(size_t(nx) * ny + 1, 0);
    for (size_t i = 0; i < n; ++i) {
        range[i] = {cellX(box[i].x0), cellY(box[i].y0), cellX(box[i].x1), cellY(box[i].y1)};
        for (int y = range[i][1]; y <= range[i][3]; ++y)
            for (int x = range[i][0]; x <= range[i][2]; ++x) ++start[size_t(y) * nx + x + 1];
    }
    for (size_t c = 0; c + 1 < start.size(); ++c) start[c + 1] += start[c];
    std::vector<uint32_t> fill(start.begin(), start.end() - 1), items(start.back());
    for (uint32_t i = 0; i < n; ++i)
        for (int y = range[i][1]; y <= range[i][3]; ++y)
            for (int x = range[i][0]; x <= range[i][2]; ++x) items[fill[size_t(y) * nx + x]++] = i;
    for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
            const size_t c = size_t(y) * nx + x;
            for (uint32_t p = start[c]; p < start[c + 1]; ++p)
                for (uint32_t q = p + 1; q < start[c + 1]; ++q) {
                    const uint32_t i = items[p], j = items[q];
                    if (std::max(range[i][0], range[j][0]) != x || std::max(range[i][1], range[j][1]) != y)
                        continue;
                    if (box[i].x1 <= box[j].x0 + tol || box[j].x1 <= box[i].x0 + tol ||
                        box[i].y1 <= box[j].y0 + tol || box[j].y1 <= box[i].y0 + tol)
                        continue;
                    if (trianglesOverlap(tris[i].data(), tris[j].data(), tol)) return true;
                }
        }
    return false;
}

// Convex hull (Andrew's monotone chain), counter-clockwise from the lowest-x (then lowest-y)
// point, without collinear points.
std::vector<Vec2d> convexHull(std::vector<Vec2d> pts) {
    std::sort(pts.begin(), pts.end(),
              [](const Vec2d& a, const Vec2d& b) { return a.x != b.x ? a.x < b.x : a.y < b.y; });
    auto same = [](const Vec2d& a, const Vec2d& b) { return a.x == b.x && a.y == b.y; };
    pts.erase(std::unique(pts.begin(), pts.end(), same), pts.end());
    if (pts.size() < 3) return pts;
    std::vector<Vec2d> hull(2 * pts.size());
    size_t k = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
        while (k >= 2 && cross2(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
        hull[k++] = pts[i];
    }
    for (size_t i = pts.size() - 1, lower = k + 1; i-- > 0;) {
        while (k >= lower && cross2(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
        hull[k++] = pts[i];
    }
    hull.resize(k - 1);
    return hull;
}

// Unit direction of the minimum-area bounding rectangle's first side: an edge of the hull
// (rotating calipers; the first of equal minima, so that an axis-aligned rectangle keeps
// the direction of its hull's first edge).
Vec2d minAreaRectDirection(const std::vector<Vec2d>& hull) {
    const size_t h = hull.size();
    auto unit = [](double x, double y) {
        const double l = std::sqrt(x * x + y * y);
        return l > 0 ? Vec2d{x / l, y / l} : Vec2d{1, 0};
    };
    if (h < 2) return {1, 0};
    if (h == 2) return unit(hull[1].x - hull[0].x, hull[1].y - hull[0].y);
    auto along = [&](size_t i, const Vec2d& d) { return hull[i % h].x * d.x + hull[i % h].y * d.y; };
    auto across = [&](size_t i, const Vec2d& d) { return -hull[i % h].x * d.y + hull[i % h].y * d.x; };
    double best = std::numeric_limits<double>::infinity();
    Vec2d bestDir{1, 0};
    size_t right = 0, top = 0, left = 0;
    for (size_t i = 0; i < h; ++i) {
        const Vec2d d = unit(hull[(i + 1) % h].x - hull[i].x, hull[(i + 1) % h].y - hull[i].y);
        if (i == 0) {
            for (size_t j = 1; j < h; ++j) {
                if (along(j, d) > along(right, d)) right = j;
                if (across(j, d) > across(top, d)) top = j;
                if (along(j, d) < along(left, d)) left = j;
            }
        } else {
            // The extreme points move forward around a convex polygon as the edge turns.
            for (size_t s = 0; s < h && along(right + 1, d) > along(right, d); ++s) right = (right + 1) % h;
            for (size_t s = 0; s < h && across(top + 1, d) > across(top, d); ++s) top = (top + 1) % h;
            for (size_t s = 0; s < h && along(left + 1, d) < along(left, d); ++s) left = (left + 1) % h;
        }
        const double area = (along(right, d) - along(left, d)) * (across(top, d) - across(i, d));
        if (area < best * (1 - 1e-12)) {
            best = area;
            bestDir = d;
        }
    }
    return bestDir;
}

// Builds charts from lists of regions, checking each (cone, overlap) and splitting the ones
// that fail. Charts are grown within `growCone` and checked against `cone`, a hair wider,
// so that rounding (the mean normal summed again, face by face) does not fail a chart.
class ChartBuilder {
public:
    ChartBuilder(const Object& obj, const Regions& regions, Grower& grower, double cone, double growCone)
        : m_obj(obj), m_r(regions), m_grower(grower), m_cosCone(std::cos(cone)), m_growCone(growCone),
          m_seen(obj.positions.size(), 0) {}

    void add(const std::vector<uint32_t>& chart, std::vector<Chart>& out) {
        std::vector<std::vector<uint32_t>> pending{chart};
        std::vector<uint32_t> faces;
        Chart c;
        while (!pending.empty()) {
            const std::vector<uint32_t> regions = std::move(pending.back());
            pending.pop_back();
            faces.clear();
            for (uint32_t g : regions) faces.insert(faces.end(), m_r.faces.begin(g), m_r.faces.end(g));
            std::sort(faces.begin(), faces.end());
            if (project(faces, c)) {
                out.push_back(std::move(c));
            } else if (regions.size() > 1) {
                // Each part is smaller (it lacks the other part's seed), so this ends.
                for (auto& part : m_grower.split(regions, m_growCone)) pending.push_back(std::move(part));
            } else {
                // One coplanar region folding over itself in its own plane: its faces apart.
                for (uint32_t f : faces) {
                    project({f}, c);
                    out.push_back(c);
                }
            }
        }
    }

private:
    // Fills `c` for `faces` (ascending); false when a face leaves the cone around their mean
    // normal or two of their projected triangles overlap (a single face always passes).
    bool project(const std::vector<uint32_t>& faces, Chart& c) {
        Vec3 sum;
        for (uint32_t f : faces) sum += areaVector(m_obj, m_obj.faces[f]);
        const Vec3 n = normalize(sum);
        const bool single = faces.size() == 1;
        for (uint32_t f : faces)
            if (!single && dot(m_r.faceNormal[f], n) < m_cosCone) return false;
        Vec3 t, b;
        orthonormalBasis(n, t, b);
        const Vec3 origin = m_obj.positions[m_obj.faces[faces.front()].v[0]];
        auto to2 = [&](uint32_t v) {
            const Vec3 d = m_obj.positions[v] - origin;
            return Vec2d{dot(d, t), dot(d, b)};
        };
        m_points.clear();
        m_tris.clear();
        ++m_stamp;
        for (uint32_t f : faces) {
            const Face& face = m_obj.faces[f];
            Vec2d p[4];
            for (int k = 0; k < face.count; ++k) {
                p[k] = to2(face.v[k]);
                if (m_seen[face.v[k]] != m_stamp) {  // each position once for the hull
                    m_seen[face.v[k]] = m_stamp;
                    m_points.push_back(p[k]);
                }
            }
            m_tris.push_back({p[0], p[1], p[2]});
            if (face.count == 4) m_tris.push_back({p[0], p[2], p[3]});
        }
        if (!single && anyOverlap(m_tris)) return false;
        const Vec2d d = minAreaRectDirection(convexHull(m_points));
        c.faces = faces;
        c.origin = origin;
        c.axisU = normalize(t * d.x + b * d.y);
        c.axisV = cross(n, c.axisU);
        c.normal = cross(c.axisU, c.axisV);
        c.umin = c.vmin = std::numeric_limits<double>::infinity();
        c.umax = c.vmax = -std::numeric_limits<double>::infinity();
        for (uint32_t f : faces)
            for (int k = 0; k < m_obj.faces[f].count; ++k) {
                const Vec2 q = chartCoordinates(c, m_obj.positions[m_obj.faces[f].v[k]]);
                c.umin = std::min(c.umin, q.u);
                c.umax = std::max(c.umax, q.u);
                c.vmin = std::min(c.vmin, q.v);
                c.vmax = std::max(c.vmax, q.v);
            }
        return true;
    }

    const Object& m_obj;
    const Regions& m_r;
    Grower& m_grower;
    double m_cosCone, m_growCone;
    std::vector<Vec2d> m_points;
    std::vector<std::array<Vec2d, 3>> m_tris;
    std::vector<uint32_t> m_seen;  // per position: the stamp of the last chart using it
    uint32_t m_stamp = 0;
};

}  // namespace

void ChartOptions::validate() const {
    if (!(maxConeAngleDeg > 0 && maxConeAngleDeg <= 89))
        throw Error("chart options: maxConeAngleDeg = " + std::to_string(maxConeAngleDeg) +
                    " is outside (0, 89]");
    if (!(mergeAreaFraction >= 0) || !std::isfinite(mergeAreaFraction))
        throw Error("chart options: mergeAreaFraction = " + std::to_string(mergeAreaFraction) +
                    " must be a finite number >= 0");
    if (relaxRounds < 0 || relaxRounds > 100)
        throw Error("chart options: relaxRounds = " + std::to_string(relaxRounds) + " is outside 0..100");
}

std::vector<Chart> segmentCharts(const Object& obj, const ChartOptions& options) {
    options.validate();
    const Regions regions = makeRegions(obj);
    if (regions.size() == 0) return {};
    // Charts grow a hair inside the cone (see ChartBuilder).
    const double cone = options.maxConeAngleDeg * kPi / 180 * (1 - 1e-9);
    Grower grower(regions);
    std::vector<uint32_t> all(regions.size());
    std::iota(all.begin(), all.end(), 0u);
    // Sequential growth, then Lloyd steps (each followed by merging the small charts, which
    // the relaxed charts' slack often allows).
    std::vector<std::vector<uint32_t>> grown = grower.grow(all, cone);
    const double total = std::accumulate(regions.area.begin(), regions.area.end(), 0.0);
    std::vector<double> cosWithin(regions.size());
    for (size_t g = 0; g < regions.size(); ++g)
        cosWithin[g] = cone >= regions.spread[g]
                           ? std::cos(cone) * regions.cosSpread[g] + std::sin(cone) * regions.sinSpread[g]
                           : 2;
    auto merge = [&] {
        if (options.mergeAreaFraction > 0)
            mergeSmall(regions, grown, options.mergeAreaFraction * total / double(grown.size()), cosWithin);
    };
    merge();
    for (int round = 0; round < options.relaxRounds; ++round) {
        grown = grower.regrow(all, cone, grown);
        merge();
    }
    std::vector<Chart> charts;
    ChartBuilder builder(obj, regions, grower, options.maxConeAngleDeg * kPi / 180, cone);
    for (const auto& g : grown) builder.add(g, charts);
    std::sort(charts.begin(), charts.end(),
              [](const Chart& a, const Chart& b) { return a.faces.front() < b.faces.front(); });
    return charts;
}

Vec2 chartCoordinates(const Chart& chart, const Vec3& p) {
    const Vec3 d = p - chart.origin;
    return {dot(d, chart.axisU), dot(d, chart.axisV)};
}

namespace {

// One page's skyline: segments left to right covering [0, width), each at the height (y,
// downwards from the top edge) below which the page is free.
struct Skyline {
    struct Segment {
        int x, y, w;
    };
    std::vector<Segment> segs;

    // Lowest y at which a w × h rectangle fits with its left edge at segment i, or -1.
    int fitAt(size_t i, int w, int h, int pageW, int pageH) const {
        const int x = segs[i].x;
        if (x + w > pageW) return -1;
        int y = 0;
        for (size_t j = i; j < segs.size() && segs[j].x < x + w; ++j) {
            y = std::max(y, segs[j].y);
            if (y + h > pageH) return -1;
        }
        return y;
    }

    // Places a w × h rectangle at (segs[i].x, y), y from fitAt.
    void place(size_t i, int w, int h, int y) {
        const int x = segs[i].x;
        segs.insert(segs.begin() + long(i), Segment{x, y + h, w});
        // Trim the segments the rectangle now covers.
        size_t j = i + 1;
        while (j < segs.size() && segs[j].x < x + w) {
            const int end = segs[j].x + segs[j].w;
            if (end <= x + w) {
                segs.erase(segs.begin() + long(j));
            } else {
                segs[j].w = end - (x + w);
                segs[j].x = x + w;
                break;
            }
        }
        // Merge neighbours at equal height.
        for (size_t k = 0; k + 1 < segs.size();) {
            if (segs[k].y == segs[k + 1].y) {
                segs[k].w += segs[k + 1].w;
                segs.erase(segs.begin() + long(k) + 1);
            } else {
                ++k;
            }
        }
    }
};

}  // namespace

std::vector<PackPlacement> packRects(const std::vector<PackItem>& items, int pageW, int pageH,
                                     bool allowRotation) {
    std::vector<PackPlacement> out(items.size());
    if (pageW <= 0 || pageH <= 0) return out;
    std::vector<size_t> order(items.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        const int la = std::max(items[a].w, items[a].h), lb = std::max(items[b].w, items[b].h);
        if (la != lb) return la > lb;
        const int sa = std::min(items[a].w, items[a].h), sb = std::min(items[b].w, items[b].h);
        if (sa != sb) return sa > sb;
        return a < b;
    });
    std::vector<Skyline> pages;
    for (size_t item : order) {
        const int w = items[item].w, h = items[item].h;
        if (w <= 0 || h <= 0) continue;
        const bool fitsPlain = w <= pageW && h <= pageH;
        const bool fitsRotated = allowRotation && h <= pageW && w <= pageH;
        if (!fitsPlain && !fitsRotated) continue;
        for (size_t p = 0; p <= pages.size(); ++p) {
            if (p == pages.size()) pages.push_back({{{0, 0, pageW}}});
            Skyline& sky = pages[p];
            // Bottom-left: lowest top edge, then leftmost, then unrotated.
            long bestTop = std::numeric_limits<long>::max();
            int bestX = 0, bestY = 0;
            size_t bestSeg = 0;
            bool bestRotated = false;
            for (int rot = 0; rot < 2; ++rot) {
                if (rot == 0 ? !fitsPlain : !fitsRotated) continue;
                const int rw = rot ? h : w, rh = rot ? w : h;
                for (size_t i = 0; i < sky.segs.size(); ++i) {
                    const int y = sky.fitAt(i, rw, rh, pageW, pageH);
                    if (y < 0) continue;
                    const long top = long(y) + rh;
                    if (top < bestTop || (top == bestTop && sky.segs[i].x < bestX)) {
                        bestTop = top;
                        bestX = sky.segs[i].x;
                        bestY = y;
                        bestSeg = i;
                        bestRotated = rot == 1;
                    }
                }
            }
            if (bestTop == std::numeric_limits<long>::max()) continue;
            sky.place(bestSeg, bestRotated ? h : w, bestRotated ? w : h, bestY);
            out[item] = {int(p), bestX, bestY, bestRotated};
            break;
        }
    }
    return out;
}

PackItem chartItem(const Chart& chart, double texelsPerUnit, int padding) {
    return {int(std::ceil((chart.umax - chart.umin) * texelsPerUnit)) + 1 + 2 * padding,
            int(std::ceil((chart.vmax - chart.vmin) * texelsPerUnit)) + 1 + 2 * padding};
}

Vec2 chartTexel(const Chart& chart, const PackPlacement& at, const Vec3& p, double texelsPerUnit,
                int padding) {
    const Vec2 q = chartCoordinates(chart, p);
    const double x0 = at.x + padding + 0.5, y0 = at.y + padding + 0.5;
    if (!at.rotated)
        return {x0 + (q.u - chart.umin) * texelsPerUnit, y0 + (chart.vmax - q.v) * texelsPerUnit};
    return {x0 + (chart.vmax - q.v) * texelsPerUnit, y0 + (chart.umax - q.u) * texelsPerUnit};
}

}  // namespace dirclust::io
