// Statistics of the mismatch diagnosis (no I/O): the score (Lagrange
// multiplier) test for a physics term left out of a calibrated model, and
// the information criterion that decides whether adding it is worth a
// parameter.
//
// Data are whitened residuals r (simulation - recording, divided by each
// point's noise s.d.), the whitened Jacobian Jp of the calibrated (free)
// parameters and the candidate's fingerprint je (the change of every
// residual when the effect is switched on at a moderate strength). With
// M = I - Jp (Jp'Jp)^-1 Jp' and a = M je, the statistic is
//   LM = (a'r)^2 / var(a'r),
// the r'M je (je'M je)^-1 je'M r / sigma^2 for one column, where the
// noise variance along a is measured from noise realisations (reruns on
// other packing seeds, which are smooth curve-wide offsets rather than white
// noise) plus the recordings' white scatter. With var estimated from K
// realisations (and a known white part), LM ~ F(1, nu) under the null
// hypothesis that the effect is absent, nu the Welch-Satterthwaite degrees
// of freedom (K when the estimated part dominates).
#pragma once
#include <Eigen/Dense>
#include <vector>

namespace demcal {

struct OmittedEffectScore {
  double statistic = 0;           // LM
  double p_value = 1;             // upper tail of F(1, effective_dof)
  int noise_dof = 0;              // realisations behind the estimated variance
  double effective_dof = 0;       // Welch-Satterthwaite, with the known white part
  double explained_fraction = 0;  // of M r's sum of squares the effect removes
  // Linearised effect strength that best removes the residual, in units of
  // the fingerprint's step, and its standard error. Negative = the data ask
  // for the opposite of the effect (not admissible for a one-sided effect).
  double strength = 0, strength_se = 0;
  bool identifiable = true;  // false: the fingerprint lies in the span of Jp
  // Per residual: the part of the projected residual M r the effect removes
  // (a * strength, whitened); for "which tests and strains it explains".
  Eigen::VectorXd removed;
  Eigen::VectorXd projected_residual;  // M r
};

// `noise`: whitened noise realisations (same length as r); `white_variance`:
// per-point variance of the white part (whitened units), may be empty.
// Jp may have zero columns (nothing free). Throws std::invalid_argument on
// mismatched sizes or no noise realisations.
OmittedEffectScore ScoreOmittedEffect(const Eigen::VectorXd& r, const Eigen::MatrixXd& Jp,
                                      const Eigen::VectorXd& je,
                                      const std::vector<Eigen::VectorXd>& noise,
                                      const Eigen::VectorXd& white_variance);

// The held-out (cross-validated) form: the free parameters are fitted to
// the rows that are not `held` only (linearised: their least-squares step
// on those rows of Jp), and the effect is tested on the held rows' errors
// of that prediction. With P v = v_H - J_H J_F^+ v_F (then the directions of
// Jp that the fitted rows do not determine projected out of the held rows,
// as if fitted there), g = P je and e = P r, the statistic is
// (g'e)^2 / var(g'P n), the variance measured along P'g as above; under the
// null e = P n, whatever the free parameters' offset, so the rejection rate
// is alpha. It asks what the fitted rows' parameters fail to predict: an
// effect that acts on the fitted rows only is seen too (the parameters it
// pulls mispredict the held ones). `removed` and `projected_residual` are
// zero on the fitted rows. Throws std::invalid_argument as above, and when
// `held` has the wrong length or no row or every row held.
OmittedEffectScore ScoreOmittedEffectHeldOut(const Eigen::VectorXd& r, const Eigen::MatrixXd& Jp,
                                             const std::vector<bool>& held,
                                             const Eigen::VectorXd& je,
                                             const std::vector<Eigen::VectorXd>& noise,
                                             const Eigen::VectorXd& white_variance);
// The operator P above (held rows x all rows).
Eigen::MatrixXd HeldOutPrediction(const Eigen::MatrixXd& Jp, const std::vector<bool>& held);
// The held-out test with P = HeldOutPrediction(Jp, held) given: one P for
// every fingerprint of a design.
OmittedEffectScore ScoreOnHeldOutPrediction(const Eigen::VectorXd& r, const Eigen::MatrixXd& P,
                                            const std::vector<bool>& held,
                                            const Eigen::VectorXd& je,
                                            const std::vector<Eigen::VectorXd>& noise,
                                            const Eigen::VectorXd& white_variance);

// The standard error of column k's coefficient in the linear model r = J x
// + noise with every other column free (marginal, not conditional on them):
// sqrt(var(a'noise)) / a'a with a = column k with the others' span removed,
// the variance measured as in ScoreOmittedEffect (realisations plus the known
// white part). A fit's own Jacobian at its point gives the fitted
// parameter's error; a column the others nearly reproduce gets a large one
// (infinite when they reproduce it exactly). Throws std::invalid_argument on
// a wrong k, mismatched sizes or neither realisations nor a white part.
double MarginalStandardError(const Eigen::MatrixXd& J, Eigen::Index k,
                             const std::vector<Eigen::VectorXd>& noise,
                             const Eigen::VectorXd& white_variance);

// The smallest strength (in the fingerprint step's units, from neutral)
// that the score test above detects at significance `alpha` with
// probability `power`, for the same design and noise: (t_{1-alpha/2} +
// t_{power}) x strength_se on the score's degrees of freedom (its
// statistic's square root is that t under the alternative, linearised).
// Infinite when the free parameters reproduce the fingerprint.
double DetectionLimit(const OmittedEffectScore& score, double alpha, double power);

// The variance of a'e for the noise above: the realisations' mean square
// along a (estimated, on K = noise.size() degrees of freedom) plus the known
// white part a' diag(white) a, and the Welch-Satterthwaite degrees of
// freedom of their sum. `who` names the caller in the errors (sizes).
struct NoiseVarianceAlong {
  double estimated = 0, known = 0, effective_dof = 1e6;
  double total() const { return estimated + known; }
};
NoiseVarianceAlong VarianceAlong(const Eigen::VectorXd& a,
                                 const std::vector<Eigen::VectorXd>& noise,
                                 const Eigen::VectorXd& white_variance, const char* who);

// The residual with Jp's span removed: M r.
Eigen::VectorXd ProjectOut(const Eigen::MatrixXd& Jp, const Eigen::VectorXd& r);

// Gaussian BIC with unknown variance: n ln(rss / n) + k ln n.
double GaussianBic(double rss, int n, int k);

// Upper tail P(F > x) of the F(d1, d2) distribution.
double FUpperTail(double x, double d1, double d2);

}  // namespace demcal
