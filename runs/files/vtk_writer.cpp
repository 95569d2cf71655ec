#include "vtk_writer.h"

#include <fmt/format.h>

#include <cstdio>
#include <stdexcept>
#include <unordered_map>

#include "runs/files/output_file.h"

namespace demcal {

namespace {
void Header(std::FILE* f, size_t points, size_t verts, size_t lines) {
  fmt::print(f,
             "<?xml version=\"1.0\"?>\n"
             "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
             "<PolyData>\n<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"{}\" "
             "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n",
             points, verts, lines);
}

void Footer(std::FILE* f) { fmt::print(f, "</Piece>\n</PolyData>\n</VTKFile>\n"); }

template <typename F>
void Array(std::FILE* f, const char* type, const char* name, int components, size_t n, F value) {
  fmt::print(f, "<DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"ascii\">\n",
             type, name, components);
  for (size_t i = 0; i < n; ++i) fmt::print(f, "{}\n", value(i));
  fmt::print(f, "</DataArray>\n");
}

void Points(std::FILE* f, const ParticleSnapshot& s) {
  fmt::print(f, "<Points>\n");
  Array(f, "Float64", "Points", 3, s.x.size(),
        [&](size_t i) { return fmt::format("{:.9g} {:.9g} {:.9g}", s.x[i], s.y[i], s.z[i]); });
  fmt::print(f, "</Points>\n");
}
}  // namespace

void WriteParticlesVtp(const std::string& path, const ParticleSnapshot& s) {
  std::FILE* f = OpenForWriting(path);
  const size_t n = s.x.size();
  Header(f, n, n, 0);
  Points(f, s);
  fmt::print(f, "<PointData Scalars=\"radius\">\n");
  Array(f, "Float64", "radius", 1, n, [&](size_t i) { return fmt::format("{:.9g}", s.radius[i]); });
  Array(f, "Float64", "velocity", 3, n,
        [&](size_t i) { return fmt::format("{:.6g} {:.6g} {:.6g}", s.vx[i], s.vy[i], s.vz[i]); });
  Array(f, "UInt8", "group", 1, n, [&](size_t i) { return std::to_string(s.group[i]); });
  Array(f, "UInt32", "tag", 1, n, [&](size_t i) { return std::to_string(s.tag[i]); });
  fmt::print(f, "</PointData>\n<Verts>\n");
  Array(f, "Int64", "connectivity", 1, n, [&](size_t i) { return std::to_string(i); });
  Array(f, "Int64", "offsets", 1, n, [&](size_t i) { return std::to_string(i + 1); });
  fmt::print(f, "</Verts>\n");
  Footer(f);
  std::fclose(f);
}

void WriteContactsVtp(const std::string& path, const ParticleSnapshot& s) {
  std::unordered_map<uint32_t, size_t> at;
  for (size_t i = 0; i < s.tag.size(); ++i) at[s.tag[i]] = i;
  std::FILE* f = OpenForWriting(path);
  const size_t n = s.x.size(), m = s.tag_i.size();
  Header(f, n, 0, m);
  Points(f, s);
  fmt::print(f, "<CellData Scalars=\"normal_force\">\n");
  Array(f, "Float64", "normal_force", 1, m,
        [&](size_t k) { return fmt::format("{:.6g}", s.fn[k]); });
  Array(f, "Float64", "shear_force", 1, m,
        [&](size_t k) { return fmt::format("{:.6g}", s.fs[k]); });
  Array(f, "UInt8", "bonded", 1, m, [&](size_t k) { return std::to_string(s.bonded[k]); });
  // 0 soil-soil, 1 soil-grid, 2 grid-grid.
  Array(f, "UInt8", "kind", 1, m, [&](size_t k) {
    return std::to_string(s.group[at.at(s.tag_i[k])] + s.group[at.at(s.tag_j[k])]);
  });
  fmt::print(f, "</CellData>\n<Lines>\n");
  Array(f, "Int64", "connectivity", 1, m,
        [&](size_t k) { return fmt::format("{} {}", at.at(s.tag_i[k]), at.at(s.tag_j[k])); });
  Array(f, "Int64", "offsets", 1, m, [&](size_t k) { return std::to_string(2 * (k + 1)); });
  fmt::print(f, "</Lines>\n");
  Footer(f);
  std::fclose(f);
}

}  // namespace demcal
