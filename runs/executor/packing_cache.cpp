#include "packing_cache.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <sstream>
#include <string>
#include <thread>

#include "runs/files/h5_file.h"

namespace demcal {

PackingOptions PackingOptionsFor(const MicroParameters& clay, double scale, uint64_t seed,
                                 int threads) {
  // A packing is a geometric sample of the specimen: only porosity and
  // density come from the material. The contact law used while packing is
  // always Table 5's, so runs of any stiffness or friction on one seed share
  // one packing (the calibration's common random numbers; `demcal triaxial
  // --params calibrated.toml` reproduces a calibration run), and stiff
  // materials do not make the radius expansion violent.
  const MicroParameters table5;
  PackingOptions o;
  o.geometry.scale = scale;
  o.porosity = clay.porosity;
  o.density = clay.density;
  o.effective_modulus = table5.effective_modulus;
  o.stiffness_ratio = table5.stiffness_ratio;
  o.friction = table5.friction;
  o.seed = seed;
  o.threads = threads;
  return o;
}

std::string DefaultCacheDir() {
  if (const char* d = std::getenv("DEMCAL_CACHE")) return d;
  if (const char* h = std::getenv("HOME")) return std::string(h) + "/.cache/demcal";
  return ".demcal-cache";
}

namespace {
// FNV-1a: a stable hash across runs and compilers (std::hash is not).
uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}
}  // namespace

void WritePacking(const std::string& path, const Packing& p, const std::string& key) {
  H5File f(path, H5File::kCreate);
  f.Write("/x", p.x);
  f.Write("/y", p.y);
  f.Write("/z", p.z);
  f.Write("/radius", p.radius);
  f.Attribute("/", "key", key);
  f.Attribute("/", "cell_height", p.cell_height);
  f.Attribute("/", "cell_radius", p.cell_radius);
  f.Attribute("/", "z_bottom", p.z_bottom);
  f.Attribute("/", "porosity", p.porosity);
  f.Attribute("/", "steps", static_cast<double>(p.steps));
  f.Attribute("/", "wall_time_s", p.wall_time_s);
}

Packing ReadPacking(const std::string& path, std::string* key) {
  H5File f(path, H5File::kRead);
  Packing p;
  p.x = f.ReadDoubles("/x");
  p.y = f.ReadDoubles("/y");
  p.z = f.ReadDoubles("/z");
  p.radius = f.ReadDoubles("/radius");
  if (key) *key = f.ReadStringAttribute("/", "key");
  p.cell_height = f.ReadDoubleAttribute("/", "cell_height");
  p.cell_radius = f.ReadDoubleAttribute("/", "cell_radius");
  p.z_bottom = f.ReadDoubleAttribute("/", "z_bottom");
  p.porosity = f.ReadDoubleAttribute("/", "porosity");
  p.steps = static_cast<uint64_t>(f.ReadDoubleAttribute("/", "steps"));
  p.wall_time_s = f.ReadDoubleAttribute("/", "wall_time_s");
  return p;
}

Packing LoadOrGeneratePacking(const PackingOptions& options, const std::string& cache_dir,
                              const ProgressFn& progress, bool* from_cache) {
  const std::string key = options.Key();
  char name[64];
  std::snprintf(name, sizeof(name), "packing-%016llx.h5",
                static_cast<unsigned long long>(Fnv1a(key)));
  const std::filesystem::path path = std::filesystem::path(cache_dir) / name;
  if (std::filesystem::exists(path)) {
    try {
      std::string stored;
      Packing p = ReadPacking(path.string(), &stored);
      if (stored == key) {
        if (from_cache) *from_cache = true;
        return p;
      }
    } catch (const std::exception&) {
      // A damaged cache file is regenerated below.
    }
  }
  Packing p = GeneratePacking(options, progress);
  std::filesystem::create_directories(cache_dir);
  // Write to a temporary name, then rename: a killed run leaves no half file.
  // Unique per process and thread: campaign workers may make the same packing.
  const std::filesystem::path tmp =
      path.string() + "." + std::to_string(::getpid()) + "." +
      std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id())) + ".tmp";
  WritePacking(tmp.string(), p, key);
  std::filesystem::rename(tmp, path);
  if (from_cache) *from_cache = false;
  return p;
}

}  // namespace demcal
