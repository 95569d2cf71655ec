#include "omitted_effect_score.h"

#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace demcal {

Eigen::VectorXd ProjectOut(const Eigen::MatrixXd& Jp, const Eigen::VectorXd& r) {
  if (Jp.cols() == 0) return r;
  if (Jp.rows() != r.size()) throw std::invalid_argument("ProjectOut: Jp and r differ in rows");
  // Rank-revealing: collinear free parameters (common with noisy DEM
  // Jacobians) must not make the projection blow up.
  const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(Jp);
  return r - Jp * cod.solve(r);
}

double FUpperTail(double x, double d1, double d2) {
  if (!(x > 0)) return 1.0;
  return gsl_cdf_fdist_Q(x, d1, d2);
}

double GaussianBic(double rss, int n, int k) {
  if (n <= 0) throw std::invalid_argument("GaussianBic: no data");
  const double floor = 1e-300;
  return n * std::log(std::max(rss, floor) / n) + k * std::log(static_cast<double>(n));
}

NoiseVarianceAlong VarianceAlong(const Eigen::VectorXd& a,
                                 const std::vector<Eigen::VectorXd>& noise,
                                 const Eigen::VectorXd& white_variance, const char* who) {
  const Eigen::Index n = a.size();
  if (white_variance.size() != 0 && white_variance.size() != n)
    throw std::invalid_argument(std::string(who) + ": white_variance has the wrong length");
  NoiseVarianceAlong v;
  for (const auto& d : noise) {
    if (d.size() != n) throw std::invalid_argument(std::string(who) + ": noise of wrong length");
    const double p = a.dot(d);
    v.estimated += p * p / noise.size();
  }
  if (white_variance.size() == n) v.known = a.cwiseProduct(a).dot(white_variance);
  // Welch-Satterthwaite: K degrees of freedom for the estimated part, the
  // known white part exact; F(1, K) alone would be far too conservative
  // when the white part dominates.
  const double var = v.estimated + v.known, k = static_cast<double>(noise.size());
  v.effective_dof =
      v.estimated > 0 ? std::min(1e6, var * var / (v.estimated * v.estimated / k)) : 1e6;
  return v;
}

double MarginalStandardError(const Eigen::MatrixXd& J, Eigen::Index k,
                             const std::vector<Eigen::VectorXd>& noise,
                             const Eigen::VectorXd& white_variance) {
  if (k < 0 || k >= J.cols())
    throw std::invalid_argument("MarginalStandardError: column " + std::to_string(k) +
                                " of a Jacobian with " + std::to_string(J.cols()));
  if (noise.empty() && white_variance.size() == 0)
    throw std::invalid_argument("MarginalStandardError: no noise realisations or white part");
  Eigen::MatrixXd others(J.rows(), J.cols() - 1);
  for (Eigen::Index j = 0, c = 0; j < J.cols(); ++j)
    if (j != k) others.col(c++) = J.col(j);
  const Eigen::VectorXd a = ProjectOut(others, J.col(k));
  const double aa = a.squaredNorm();
  // Reproduced to rounding (1e-10 of its length): no information on it.
  if (!(aa > 1e-20 * J.col(k).squaredNorm())) return HUGE_VAL;
  const NoiseVarianceAlong v = VarianceAlong(a, noise, white_variance, "MarginalStandardError");
  return std::sqrt(v.estimated + v.known) / aa;
}

namespace {

// The score z = a'r of a fingerprint whose projection has squared length
// aa: the statistic z^2 / var(a'n), its F(1, nu) tail, and the linearised
// strength (r + projected fingerprint x s = min => s = -z / aa: the
// residual is simulation - data, so the effect must move the simulation by
// -r) with its standard error.
void ScoreAlong(double z, double aa, const Eigen::VectorXd& a,
                const std::vector<Eigen::VectorXd>& noise, const Eigen::VectorXd& white_variance,
                const char* who, OmittedEffectScore* t) {
  const NoiseVarianceAlong v = VarianceAlong(a, noise, white_variance, who);
  double var = v.estimated + v.known;
  if (!(var > 0)) var = 1e-300;
  t->effective_dof = v.effective_dof;
  t->statistic = z * z / var;
  t->p_value = FUpperTail(t->statistic, 1, t->effective_dof);
  t->strength = -z / aa;
  t->strength_se = std::sqrt(var) / aa;
}

}  // namespace

OmittedEffectScore ScoreOmittedEffect(const Eigen::VectorXd& r, const Eigen::MatrixXd& Jp,
                                      const Eigen::VectorXd& je,
                                      const std::vector<Eigen::VectorXd>& noise,
                                      const Eigen::VectorXd& white_variance) {
  const Eigen::Index n = r.size();
  if (je.size() != n || (Jp.cols() > 0 && Jp.rows() != n))
    throw std::invalid_argument("ScoreOmittedEffect: residuals (" + std::to_string(n) +
                                "), Jacobian and fingerprint differ in length");
  if (noise.empty())
    throw std::invalid_argument("ScoreOmittedEffect: no noise realisations (rerun seeds)");
  if (white_variance.size() != 0 && white_variance.size() != n)  // also when not identifiable
    throw std::invalid_argument("ScoreOmittedEffect: white_variance has the wrong length");
  OmittedEffectScore t;
  t.noise_dof = static_cast<int>(noise.size());
  t.projected_residual = ProjectOut(Jp, r);
  t.removed = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd a = ProjectOut(Jp, je);
  const double aa = a.squaredNorm(), jj = je.squaredNorm();
  // A fingerprint that the free parameters reproduce (all but 5% of its
  // length) cannot be told apart from a change of those parameters.
  if (!(jj > 0) || aa < 0.05 * jj) {
    t.identifiable = false;
    return t;
  }
  const double z = a.dot(r);
  ScoreAlong(z, aa, a, noise, white_variance, "ScoreOmittedEffect", &t);
  t.removed = -a * t.strength;  // = a (a'r) / a'a
  // Of what refitting the free parameters cannot remove (M r).
  const double rr = t.projected_residual.squaredNorm();
  t.explained_fraction = rr > 0 ? (z * z / aa) / rr : 0;
  return t;
}

Eigen::MatrixXd HeldOutPrediction(const Eigen::MatrixXd& Jp, const std::vector<bool>& held) {
  const Eigen::Index n = static_cast<Eigen::Index>(held.size());
  if (Jp.cols() > 0 && Jp.rows() != n)
    throw std::invalid_argument("HeldOutPrediction: Jp and the held rows differ in length");
  std::vector<Eigen::Index> fitted, out;
  for (Eigen::Index i = 0; i < n; ++i) (held[i] ? out : fitted).push_back(i);
  if (out.empty() || fitted.empty())
    throw std::invalid_argument(
        "held-out score test: hold out some rows and fit the others (held " +
        std::to_string(out.size()) + " of " + std::to_string(n) + ")");
  const Eigen::Index nh = static_cast<Eigen::Index>(out.size());
  const Eigen::Index nf = static_cast<Eigen::Index>(fitted.size());
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(nh, n);
  for (Eigen::Index h = 0; h < nh; ++h) P(h, out[h]) = 1.0;
  if (Jp.cols() == 0) return P;
  Eigen::MatrixXd JF(nf, Jp.cols()), JH(nh, Jp.cols());
  for (Eigen::Index f = 0; f < nf; ++f) JF.row(f) = Jp.row(fitted[f]);
  for (Eigen::Index h = 0; h < nh; ++h) JH.row(h) = Jp.row(out[h]);
  // The fitted rows' least-squares step, on the directions they determine;
  // the others (rank-revealing, as ProjectOut) are left to the held rows.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(JF, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  const double tol = 1e-10 * (sv.size() > 0 ? sv[0] : 0.0);
  Eigen::Index rank = 0;
  while (rank < sv.size() && sv[rank] > tol) ++rank;
  const Eigen::MatrixXd pinv = svd.matrixV().leftCols(rank) *
                               sv.head(rank).cwiseInverse().asDiagonal() *
                               svd.matrixU().leftCols(rank).transpose();
  const Eigen::MatrixXd predict = JH * pinv;  // held x fitted
  for (Eigen::Index f = 0; f < nf; ++f) P.col(fitted[f]) = -predict.col(f);
  if (rank < Jp.cols()) {
    const Eigen::MatrixXd undetermined = JH * svd.matrixV().rightCols(Jp.cols() - rank);
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(undetermined);
    P -= undetermined * cod.solve(P);  // ProjectOut on every column, one decomposition
  }
  return P;
}

OmittedEffectScore ScoreOmittedEffectHeldOut(const Eigen::VectorXd& r, const Eigen::MatrixXd& Jp,
                                             const std::vector<bool>& held,
                                             const Eigen::VectorXd& je,
                                             const std::vector<Eigen::VectorXd>& noise,
                                             const Eigen::VectorXd& white_variance) {
  const Eigen::Index n = r.size();
  if (je.size() != n || static_cast<Eigen::Index>(held.size()) != n ||
      (Jp.cols() > 0 && Jp.rows() != n))
    throw std::invalid_argument("ScoreOmittedEffectHeldOut: residuals (" + std::to_string(n) +
                                "), held rows, Jacobian and fingerprint differ in length");
  if (noise.empty())
    throw std::invalid_argument("ScoreOmittedEffectHeldOut: no noise realisations (rerun seeds)");
  if (white_variance.size() != 0 && white_variance.size() != n)
    throw std::invalid_argument("ScoreOmittedEffectHeldOut: white_variance has the wrong length");
  return ScoreOnHeldOutPrediction(r, HeldOutPrediction(Jp, held), held, je, noise, white_variance);
}

OmittedEffectScore ScoreOnHeldOutPrediction(const Eigen::VectorXd& r, const Eigen::MatrixXd& P,
                                            const std::vector<bool>& held,
                                            const Eigen::VectorXd& je,
                                            const std::vector<Eigen::VectorXd>& noise,
                                            const Eigen::VectorXd& white_variance) {
  const Eigen::Index n = r.size();
  const auto nh = static_cast<Eigen::Index>(std::count(held.begin(), held.end(), true));
  if (je.size() != n || static_cast<Eigen::Index>(held.size()) != n || P.cols() != n ||
      P.rows() != nh || noise.empty() || (white_variance.size() != 0 && white_variance.size() != n))
    throw std::invalid_argument(
        "ScoreOnHeldOutPrediction: residuals, held rows, P, fingerprint, noise or white variance "
        "do not match");
  OmittedEffectScore t;
  t.noise_dof = static_cast<int>(noise.size());
  const Eigen::VectorXd e = P * r, g = P * je;
  t.projected_residual = Eigen::VectorXd::Zero(n);
  t.removed = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0, h = 0; i < n; ++i)
    if (held[i]) t.projected_residual[i] = e[h++];
  // As the full test: not identifiable when the prediction reproduces all
  // but 5% of the effect's own held response; an effect on the fitted rows
  // only is measured against what their parameters carry over to the held
  // ones (to rounding of the whole fingerprint: nothing).
  Eigen::VectorXd je_held(e.size());
  for (Eigen::Index i = 0, h = 0; i < n; ++i)
    if (held[i]) je_held[h++] = je[i];
  const double gg = g.squaredNorm(), tiny = 1e-20 * je.squaredNorm();
  const double ref = je_held.squaredNorm() > tiny ? je_held.squaredNorm() : gg;
  if (!(gg > tiny) || gg < 0.05 * ref) {
    t.identifiable = false;
    return t;
  }
  const double z = g.dot(e);
  const Eigen::VectorXd a = P.transpose() * g;  // z = a'r; under the null a'n
  ScoreAlong(z, gg, a, noise, white_variance, "ScoreOmittedEffectHeldOut", &t);
  for (Eigen::Index i = 0, h = 0; i < n; ++i)
    if (held[i]) t.removed[i] = g[h++] * z / gg;
  const double ee = e.squaredNorm();
  t.explained_fraction = ee > 0 ? (z * z / gg) / ee : 0;
  return t;
}

double DetectionLimit(const OmittedEffectScore& s, double alpha, double power) {
  if (!(alpha > 0 && alpha < 1) || !(power > 0 && power < 1))
    throw std::invalid_argument("DetectionLimit: alpha and power must be in (0, 1)");
  if (!s.identifiable || !(s.strength_se > 0)) return HUGE_VAL;
  const double nu = std::max(s.effective_dof, 1.0);
  return (gsl_cdf_tdist_Pinv(1 - alpha / 2, nu) + gsl_cdf_tdist_Pinv(power, nu)) * s.strength_se;
}

}  // namespace demcal
