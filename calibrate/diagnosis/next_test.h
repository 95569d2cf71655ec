// The next test to run: when the diagnosis' top two explanations are not
// separated (their refits' BIC within min_bic_drop, or the kept effect's
// interval includes its neutral value, so "the effect" and "no effect" are
// the two), which further lab test would tell them apart? Each test of a
// small menu is simulated at both explanations' refitted points; the
// difference, in the test's strain windows, over the noise of the window
// means (reruns on the noise seeds at the calibrated point, the recordings'
// white scatter and the floor, as the locate step measures it), after the
// free parameters have moved to absorb what they can of it without
// spoiling the fit of the present recordings (frozen Jacobians on the
// present windows and the new ones), is the expected separation in noise
// s.d.; the menu ranks by it. A test that needs what the kernel cannot do
// (an unload-reload loop), that the recordings' format cannot hold (a
// second strain rate of the same test) or that the recordings already hold
// is listed as not offered, with the reason.
#pragma once
#include <string>
#include <vector>

#include "calibrate/diagnosis/diagnosis.h"

namespace demcal {

struct DiagnosisProblem;
struct LocateResult;
struct Fingerprints;
class ModelEvaluator;

// The menu for these recordings (DiagnosisOptions::next_tests: the kinds
// offered), and the kinds not offered with why, "kind: reason".
std::vector<NextTestOption> NextTestMenu(const LabData& lab, const DiagnosisOptions& options,
                                         std::vector<std::string>* not_offered);
// The kinds a menu may hold (DiagnosisOptions::next_tests).
const std::vector<std::string>& NextTestKinds();

// One of the two explanations: an effect refitted with the free parameters,
// or the free parameters alone (effect empty).
struct Explanation {
  std::string effect;
  ParameterSpace point;
  double bic = 0;
};

// A confusable pair in the diagnosis' last model step, or false: the step's
// effect and its best alternative when their BIC are within min_bic_drop,
// else the step's effect and its null refit when its interval includes the
// neutral value or its BIC does not beat the null refit's by min_bic_drop.
bool ConfusablePair(const std::vector<ModelStep>& steps, double min_bic_drop, Explanation* a,
                    Explanation* b, std::string* why);

// Each option of the menu simulated at both explanations; rows best first.
// Failed runs make a row with its error, not an exception.
// `present_difference`: a's minus b's window means on the present
// recordings in noise s.d. (NoiseModel::cells' order); null = none (both
// explanations fitted to them).
NextTestAdvice RecommendNextTest(const DiagnosisProblem& problem, const LocateResult& located,
                                 const Fingerprints& fingerprints, const Explanation& a,
                                 const Explanation& b, const std::string& why,
                                 ModelEvaluator& model, const DiagnosisLog& log,
                                 const std::vector<double>* present_difference = nullptr);

// What these recordings cannot see, and which further test would show it:
// for up to DiagnosisOptions::reveal_candidates candidates that are not
// observable here (the free parameters reproduce their response, or even
// their strongest value is under the detection limit) or whose typical
// strength is under their detection limit, largest response first, the
// menu simulated with the effect at its fingerprint's strength
// against the calibrated point (their difference on the present windows
// left for the free parameters to take up), and each further test's
// linearised detection limit: the strength at which the separation reaches
// t_(1-alpha/2) + t_power noise s.d. on the noise realisations' degrees of
// freedom (reveal). Also, first, the candidates a model step refitted and
// did not keep while their profile interval includes their absence
// (`steps`; RevealAdvice::unresolved): a significant score the refit could
// not turn into a kept effect is not evidence either way, and what would
// resolve it is the same question. No candidate: no runs.
std::vector<RevealAdvice> RevealUnseen(const DiagnosisProblem& problem, const LocateResult& located,
                                       const Fingerprints& fingerprints,
                                       const std::vector<CandidateScore>& ranking,
                                       const std::vector<ModelStep>& steps, ModelEvaluator& model,
                                       const DiagnosisLog& log);
// One of them in a sentence.
std::string RevealWords(const RevealAdvice& reveal);

// Before following the advice: whether `lab` holds every test of `t` with
// the channel it needs; "" or what is missing and what to do.
std::string MissingForAdvisedTest(const LabData& lab, const NextTestOption& t);
// The options of a diagnosis that follows the advice on recordings with
// the advised test: the pair's effects the only candidates (b "" = no
// effect: a alone, against its null refit), both refitted at alpha 0.49,
// one model step, no further advice.
DiagnosisOptions FollowAdviceOptions(DiagnosisOptions options, const std::string& a,
                                     const std::string& b);

// After following it: the pair's BIC gap (b's BIC - a's, positive prefers
// a) in the first model step of `s`; NaN with *why when one of the pair was
// not refitted (not admissible: its estimate at or below neutral).
double PairBicGap(const DiagnosisSummary& s, const std::string& a, const std::string& b,
                  std::string* why);

// The advice in a sentence (empty when there is none).
std::string NextTestWords(const NextTestAdvice& advice);

}  // namespace demcal
