#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/omitted_effect_score.h"

namespace demcal {

namespace {

// Weights (point noise: the reruns' realisations plus the recording's white
// scatter and a floor) and the strain-window cells of test t's block at
// offset k0; returns the block's mean noise s.d.
double AddBlock(const TestFit& f, size_t t, double white, double floor, Eigen::Index k0,
                bool volumetric, NoiseModel* nm) {
  double mean_sd = 0;
  for (size_t k = 0; k < f.grid.size(); ++k) {
    double var = white + floor * floor;
    for (const auto& d : nm->realisations) var += d[k0 + k] * d[k0 + k] / nm->realisations.size();
    // A recording without scatter and a noiseless model (identical reruns)
    // would leave no variance: keep the point out then.
    nm->weight[k0 + k] = var > 0 ? 1 / std::sqrt(var) : 0.0;
    nm->white_kpa2[k0 + k] = white + floor * floor;
    mean_sd += std::sqrt(var) / f.grid.size();
  }
  const std::vector<int> win = WindowOfPoints(f);
  for (int w = 0; w < 4; ++w) {
    ResidualCell c;
    c.test = t;
    c.window = w;
    c.offset = k0;
    c.volumetric = volumetric;
    for (size_t k = 0; k < f.grid.size(); ++k)
      if (win[k] == w) c.points.push_back(static_cast<int>(k0 + k));
    if (!c.points.empty()) nm->cells.push_back(c);
  }
  return mean_sd;
}

}  // namespace

NoiseModel MeasureNoise(const DiagnosisProblem& p, const Evaluated& base,
                        const std::vector<Eigen::VectorXd>& reruns,
                        std::vector<double>* noise_sd_kpa) {
  const DiagnosisOptions& o = p.options;
  const LabData& lab = *p.lab;
  NoiseModel nm;
  // One rerun minus the model's mean has variance s^2 (1 + 1/ns); the
  // residual has s^2 (1/nrec + 1/ns) when each recorded curve is the mean
  // of nrec specimens (1 for a lab test): rescale to the latter.
  const double ns = static_cast<double>(o.packing_seeds.size());
  const double f = std::sqrt((1.0 / o.recording_replicates + 1.0 / ns) / (1.0 + 1.0 / ns));
  for (const Eigen::VectorXd& r : reruns) nm.realisations.push_back(f * (r - base.r));
  const Eigen::Index n = base.r.size();
  nm.white_kpa2 = Eigen::VectorXd::Zero(n);
  nm.weight = Eigen::VectorXd::Zero(n);
  Eigen::Index k0 = 0;
  for (size_t t = 0; t < base.fits.size(); ++t) {
    const TestFit& ft = base.fits[t];
    const double sd = AddBlock(ft, t, WhiteVariance(lab.tests[t].deviator_stress_kpa),
                               o.noise_floor_relative * ft.peak_lab_kpa, k0, false, &nm);
    if (noise_sd_kpa) noise_sd_kpa->push_back(sd);
    k0 += static_cast<Eigen::Index>(ft.grid.size());
  }
  for (size_t t : p.volumetric_tests) {
    const TestFit& ft = base.fits[t];
    std::vector<double> lab_ev;
    for (double v : lab.tests[t].volumetric_strain) lab_ev.push_back(kVolumetricUnit * v);
    double top = 0;
    for (double v : lab_ev) top = std::max(top, std::fabs(v));
    AddBlock(ft, t, WhiteVariance(lab_ev), o.noise_floor_relative * top, k0, true, &nm);
    k0 += static_cast<Eigen::Index>(ft.grid.size());
  }
  return nm;
}

LocateResult Locate(const DiagnosisProblem& p, ResidualEvaluator& ev, const DiagnosisLog& log) {
  const DiagnosisOptions& o = p.options;
  const LabData& lab = *p.lab;
  auto say = [&](const std::string& m) {
    if (log) log(m);
  };
  say("locate: " + std::to_string(lab.tests.size()) + " recorded tests, " +
      std::to_string(o.packing_seeds.size()) + " packing seed(s) + " +
      std::to_string(o.noise_seeds.size()) + " noise seeds");
  LocateResult out;
  const auto base = ev.Evaluate({p.space}, o.packing_seeds);
  if (!base[0].ok)
    throw std::runtime_error("the model at --params failed on a recorded test: " + base[0].error);
  out.base = base[0];
  std::vector<Eigen::VectorXd> reruns;
  for (uint64_t seed : o.noise_seeds) {
    const auto e = ev.Evaluate({p.space}, {seed});
    if (!e[0].ok) throw std::runtime_error("a noise rerun failed: " + e[0].error);
    reruns.push_back(e[0].r);
    if (seed == o.noise_seeds.front()) {
      out.fingerprint_base_r = e[0].r;
      out.fingerprint_base_fits = e[0].fits;
    }
  }
  out.noise = MeasureNoise(p, out.base, reruns, &out.noise_sd_kpa);
  const NoiseModel& nm = out.noise;
  {
    Eigen::Index k0 = 0;
    for (const TestFit& f : out.base.fits) {
      std::vector<double> rt;
      for (size_t k = 0; k < f.grid.size(); ++k) rt.push_back(out.base.r[k0 + k]);
      out.residual_kpa.push_back(rt);
      k0 += static_cast<Eigen::Index>(f.grid.size());
    }
  }
  const std::vector<double> m = nm.CellMeans(out.base.r), sd = nm.CellNoise();
  for (size_t c = 0; c < nm.cells.size(); ++c) {
    const ResidualCell& cell = nm.cells[c];
    const TestFit& f = out.base.fits[cell.test];
    LocatedWindow lw;
    lw.sigma3_kpa = f.sigma3_kpa;
    lw.layers = f.layers;
    lw.window = kDiagnosisWindows[cell.window];
    if (cell.volumetric) lw.observable = "volumetric_strain";
    const Eigen::Index first = cell.points.front(), last = cell.points.back();
    lw.strain_from = f.grid[first - cell.offset];
    lw.strain_to = f.grid[last - cell.offset];
    lw.mean_residual_kpa = m[c];
    lw.noise_kpa = sd[c];
    lw.exceeds = std::fabs(lw.mean_residual_kpa) > o.locate_z * lw.noise_kpa;
    out.windows.push_back(lw);
  }
  out.bic_before = nm.Bic(out.base.r, static_cast<int>(p.free.size()));
  int located = 0;
  for (const auto& w : out.windows) located += w.exceeds;
  say("locate: " + std::to_string(located) + " of " + std::to_string(out.windows.size()) +
      " windows exceed the noise");
  return out;
}

void LocateHeldOut(const DiagnosisProblem& p, const Eigen::MatrixXd& free_jacobian,
                   LocateResult* located) {
  const NoiseModel& nm = located->noise;
  const std::vector<bool> held = HeldRows(p, nm);
  for (size_t c = 0; c < nm.cells.size(); ++c)
    located->windows[c].held_out = held[nm.cells[c].points.front()];
  if (std::find(held.begin(), held.end(), true) == held.end()) return;
  // The weighted fit (as the refits weigh the residuals), back in kPa.
  const Eigen::VectorXd& w = nm.weight;
  const Eigen::MatrixXd P = HeldOutPrediction(w.asDiagonal() * free_jacobian, held);
  std::vector<Eigen::Index> row_of(held.size(), -1);  // residual index -> row of P
  for (Eigen::Index i = 0, h = 0; i < static_cast<Eigen::Index>(held.size()); ++i)
    if (held[i]) row_of[i] = h++;
  const Eigen::VectorXd rw = located->base.r.cwiseProduct(w), white = nm.WhiteWhitened();
  std::vector<Eigen::VectorXd> nw;
  for (const auto& d : nm.realisations) nw.push_back(d.cwiseProduct(w));
  for (size_t c = 0; c < nm.cells.size(); ++c) {
    LocatedWindow& lw = located->windows[c];
    if (!lw.held_out) continue;
    // The window mean of the prediction error is q'r_w with q the mean of
    // P's rows over the window, each unwhitened.
    Eigen::VectorXd q = Eigen::VectorXd::Zero(P.cols());
    const std::vector<int>& pts = nm.cells[c].points;
    for (int k : pts)
      if (w[k] > 0) q += P.row(row_of[k]).transpose() / (w[k] * pts.size());
    double var = q.cwiseProduct(q).dot(white);
    for (const auto& d : nw) var += q.dot(d) * q.dot(d) / nw.size();
    lw.mean_residual_kpa = q.dot(rw);
    lw.noise_kpa = std::sqrt(var);
    lw.exceeds = std::fabs(lw.mean_residual_kpa) > p.options.locate_z * lw.noise_kpa;
  }
}

}  // namespace demcal
