// Designs of experiments in the unit hypercube, and the map from unit
// coordinates to parameter values (uniform, log-uniform, normal).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace demcal {

// Rows are runs, columns are parameters, values in [0, 1).
using UnitDesign = std::vector<std::vector<double>>;

// Every combination of `levels[j]` equally spaced levels (0 and 1 included
// when a factor has two or more levels; 0.5 for a single level).
UnitDesign FullFactorial(const std::vector<int>& levels);

// Latin hypercube of n runs in d dimensions: each column has exactly one point
// in each of the n strata. Among `candidates` random hypercubes the one with
// the largest smallest pairwise distance (maximin) is kept.
UnitDesign LatinHypercube(int n, int d, uint64_t seed, int candidates = 50);

// The first n points of the d-dimensional Sobol' sequence (GSL's generator,
// Bratley-Fox direction numbers, d <= 40); GSL starts after the origin.
UnitDesign SobolSequence(int n, int d);

// Smallest pairwise Euclidean distance between rows.
double MinimumDistance(const UnitDesign& design);

enum class Distribution { kUniform, kLogUniform, kNormal };

struct ParameterRange {
  std::string name;
  Distribution distribution = Distribution::kUniform;
  // Uniform / log-uniform: the bounds; normal: mean and standard deviation.
  double a = 0, b = 1;
  bool IsValid(std::string* error) const;
  // Value at unit coordinate u in [0, 1).
  double FromUnit(double u) const;
};

Distribution ParseDistribution(const std::string& name);

}  // namespace demcal
