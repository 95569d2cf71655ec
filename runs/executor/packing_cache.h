// Packings are costly to make and shared by every test on one seed, so they
// are stored in HDF5 files named by a hash of their inputs and reused.
#pragma once
#include <string>

#include "kernel/specimen.h"

namespace demcal {

// Packing options for a specimen of this material's porosity and density
// at this scale and seed (the packing contact law is always Table 5's).
PackingOptions PackingOptionsFor(const MicroParameters& clay, double scale, uint64_t seed,
                                 int threads);

// Default cache folder: $DEMCAL_CACHE, else $HOME/.cache/demcal.
std::string DefaultCacheDir();

// Returns the cached packing for these options, or generates and stores it.
// *from_cache tells which happened.
Packing LoadOrGeneratePacking(const PackingOptions& options, const std::string& cache_dir,
                              const ProgressFn& progress, bool* from_cache);

void WritePacking(const std::string& path, const Packing& p, const std::string& key);
Packing ReadPacking(const std::string& path, std::string* key);

}  // namespace demcal
