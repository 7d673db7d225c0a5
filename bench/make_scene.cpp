// dirclust_make_scene: writes a benchmark scene, a room (inward box, tessellated walls) with
// a lamp and a grid of small cubes, with about N polygons. Used by bench/sweep.sh.
//   dirclust_make_scene N OUT.json
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: dirclust_make_scene POLYGONS OUT.json\n");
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
