// dirclust_make_scene: writes a benchmark scene.
//   dirclust_make_scene N OUT.json          a room (inward box, tessellated walls) with a lamp
//                                           and a grid of small cubes, about N polygons
//                                           (bench/sweep.sh, bench/lightmaps.sh)
//   dirclust_make_scene --blob N OUT.json   a closed smooth mesh of about N triangles without
//                                           UVs (a sphere displaced by low-frequency waves,
//                                           blob.obj) on a floor under a lamp
//                                           (bench/lightmaps.sh)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

// The blob: a lat-long sphere of radius 1 (rings × segments quads, split in triangles, fans
// at the poles) with r = 1 + 0.12 sin(3θ) cos(2φ) + 0.08 sin(5φ + θ) sin(2θ), centred 1.3 above
// the floor; outward faces.
int writeBlob(long target, const std::string& jsonPath) {
    const int rings = std::max(4, int(std::lround(std::sqrt(target / 4.0))));
    const int segments = 2 * rings;
    const std::string dir = jsonPath.substr(0, jsonPath.find_last_of('/') + 1);
    std::ofstream obj(dir + "blob.obj");
    if (!obj) {
        std::fprintf(stderr, "dirclust_make_scene: %sblob.obj: cannot write\n", dir.c_str());
        return 1;
    }
    auto point = [&](double theta, double phi) {
        const double r = 1 + 0.12 * std::sin(3 * theta) * std::cos(2 * phi) + 0.08 * std::sin(5 * phi + theta) * std::sin(2 * theta);
        obj << "v " << r * std::sin(theta) * std::cos(phi) << " " << 1.3 + r * std::cos(theta) << " "
            << r * std::sin(theta) * std::sin(phi) << "\n";
    };
    const double pi = 3.14159265358979323846;
    point(0, 0);  // vertex 1: north pole
    for (int i = 1; i < rings; ++i)
        for (int j = 0; j < segments; ++j) point(pi * i / rings, 2 * pi * j / segments);
    point(pi, 0);  // last vertex: south pole
    auto ring = [&](int i, int j) { return 2 + (i - 1) * segments + (j % segments); };
    const int south = 2 + (rings - 1) * segments;
    long triangles = 0;
    for (int j = 0; j < segments; ++j, ++triangles) obj << "f 1 " << ring(1, j + 1) << " " << ring(1, j) << "\n";
    for (int i = 1; i + 1 < rings; ++i)
        for (int j = 0; j < segments; ++j, triangles += 2) {
            const int a = ring(i, j), b = ring(i, j + 1), c = ring(i + 1, j + 1), d = ring(i + 1, j);
            obj << "f " << a << " " << b << " " << c << "\nf " << a << " " << c << " " << d << "\n";
        }
    for (int j = 0; j < segments; ++j, ++triangles)
        obj << "f " << south << " " << ring(rings - 1, j) << " " << ring(rings - 1, j + 1) << "\n";
    std::ofstream out(jsonPath);
    out << "{\n \"format\": \"dirclust-scene/1\", \"unit\": \"m\",\n"
        << " \"materials\": {\"floor\": {\"reflectance\": [0.6,0.6,0.6]}, \"blob\": {\"reflectance\": [0.7,0.5,0.3]},"
        << " \"lamp\": {\"reflectance\": [0,0,0], \"emission\": [20,20,20]}},\n \"objects\": [\n"
        << "  {\"name\": \"floor\", \"material\": \"floor\", \"quad\": [[-3,0,-3],[-3,0,3],[3,0,3],[3,0,-3]]},\n"
        << "  {\"name\": \"lamp\", \"material\": \"lamp\", \"quad\": [[-0.5,4,-0.5],[0.5,4,-0.5],[0.5,4,0.5],[-0.5,4,0.5]]},\n"
        << "  {\"name\": \"blob\", \"material\": \"blob\", \"mesh\": \"blob.obj\"}\n ],\n"
        << " \"camera\": {\"eye\": [0,2.2,6], \"target\": [0,1.1,0], \"up\": [0,1,0], \"vfov_deg\": 45,"
        << " \"resolution\": [256,192]}\n}\n";
    out.close();
    if (!obj || !out) {
        std::fprintf(stderr, "dirclust_make_scene: %s: write failed\n", jsonPath.c_str());
        return 1;
    }
    std::printf("%ld\n", triangles + 2);
    return 0;
}

int main(int argc, char** argv) {
    if (argc == 4 && std::string(argv[1]) == "--blob") {
        const long n = std::atol(argv[2]);
        if (n < 100) {
            std::fprintf(stderr, "dirclust_make_scene: --blob %s: at least 100 triangles\n", argv[2]);
            return 1;
        }
        return writeBlob(n, argv[3]);
    }
    if (argc != 3) {
        std::fprintf(stderr, "usage: dirclust_make_scene POLYGONS OUT.json | --blob TRIANGLES OUT.json\n");
        return 1;
    }
    const long target = std::atol(argv[1]);
    if (target < 100) {
        std::fprintf(stderr, "dirclust_make_scene: POLYGONS = %s must be at least 100\n", argv[1]);
        return 1;
    }
    // A fifth of the polygons on the walls (6 walls of t×t tiles), the rest on cubes.
    const int t = std::max(1, int(std::lround(std::sqrt(0.2 * target / 6.0))));
    const long cubes = std::max(1L, (target - 6L * t * t) / 6);
    const int side = std::max(1, int(std::ceil(std::cbrt(double(cubes)))));
    std::ofstream out(argv[2]);
    if (!out) {
        std::fprintf(stderr, "dirclust_make_scene: %s: cannot write\n", argv[2]);
        return 1;
    }
    out << "{\n \"format\": \"dirclust-scene/1\", \"unit\": \"m\",\n"
        << " \"materials\": {\"wall\": {\"reflectance\": [0.6,0.6,0.6]}, \"cube\": {\"reflectance\": [0.7,0.5,0.3]},"
        << " \"lamp\": {\"reflectance\": [0,0,0], \"emission\": [20,20,20]}},\n \"objects\": [\n";
    // Walls: 10 m room, each wall a t×t grid of quads (written as polygons of one object each).
    const double L = 10;
    auto wall = [&](const std::string& name, int axis, double at, bool positive) {
        out << "  {\"name\": \"" << name << "\", \"material\": \"wall\", \"mesh\": \"" << name << ".obj\"},\n";
        std::string objPath = std::string(argv[2]);
        objPath = objPath.substr(0, objPath.find_last_of('/') + 1) + name + ".obj";
        std::ofstream obj(objPath);
        if (!obj) {
            std::fprintf(stderr, "dirclust_make_scene: %s: cannot write\n", objPath.c_str());
            std::exit(1);
        }
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int j = 0; j <= t; ++j)
            for (int i = 0; i <= t; ++i) {
                double p[3];
                p[axis] = at;
                p[u] = L * i / t;
                p[v] = L * j / t;
                obj << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
            }
        for (int j = 0; j < t; ++j)
            for (int i = 0; i < t; ++i) {
                const int a = j * (t + 1) + i + 1, b = a + 1, c = a + t + 2, d = a + t + 1;
                // e_u × e_v = e_axis: (a,b,c,d) faces +axis; inward walls on the high side face −axis.
                if (positive) obj << "f " << a << " " << b << " " << c << " " << d << "\n";
                else obj << "f " << a << " " << d << " " << c << " " << b << "\n";
            }
    };
    wall("wall_x0", 0, 0, true);
    wall("wall_x1", 0, L, false);
    wall("wall_y0", 1, 0, true);
    wall("wall_y1", 1, L, false);
    wall("wall_z0", 2, 0, true);
    wall("wall_z1", 2, L, false);
    out << "  {\"name\": \"lamp\", \"material\": \"lamp\", \"quad\": [[4,9.99,4],[6,9.99,4],[6,9.99,6],[4,9.99,6]]}";
    const double pitch = 6.0 / side, size = 0.6 * pitch;
    long k = 0;
    for (int z = 0; z < side && k < cubes; ++z)
        for (int y = 0; y < side && k < cubes; ++y)
            for (int x = 0; x < side && k < cubes; ++x, ++k) {
                const double lo[3] = {2 + x * pitch, 1 + y * pitch, 2 + z * pitch};
                out << ",\n  {\"name\": \"cube" << k << "\", \"material\": \"cube\", \"box\": {\"min\": [" << lo[0] << ","
                    << lo[1] << "," << lo[2] << "], \"max\": [" << lo[0] + size << "," << lo[1] + size << ","
                    << lo[2] + size << "]}}";
            }
    out << "\n ]\n}\n";
    out.close();
    if (!out) {
        std::fprintf(stderr, "dirclust_make_scene: %s: write failed\n", argv[2]);
        return 1;
    }
    std::printf("%ld\n", 6L * t * t + 1 + 6 * k);
    return 0;
}
