#include "diagnosis_args.h"

namespace demcal {

void ApplyDiagnoseLists(const DiagnoseArgs& a, DiagnosisJobOptions* o) {
  o->effects = NameList(a.effects);
  o->free = NameList(a.free);
  o->packing_seeds = SeedList(a.packing_seeds, "--packing-seeds");
  o->noise_seeds = SeedList(a.noise_seeds, "--noise-seeds");
  o->report = !a.no_plots;
}

void AddDiagnosisOptions(CLI::App* c, DiagnosisJobOptions& o, std::string& effects,
                         std::string& free, std::string& pseeds, std::string& nseeds,
                         bool& no_plots) {
  c->add_option("--effects", effects,
                "candidate effects, comma-separated (default: all; see demcal effects)");
  c->add_option("--free", free,
                "parameters the calibration fitted, comma-separated (default: the clay "
                "stage's five + interface.grid_soil_friction with reinforced tests)");
  c->add_option("--scale", o.scale, "particle-size scale (as the calibration ran)")
      ->capture_default_str();
  c->add_option("--strain", o.strain, "axial strain at the end [-]")->capture_default_str();
  c->add_option("--loading-ramp", o.loading_ramp_strain,
                "platens start from rest over this axial strain [-]; 0.002 as the "
                "calibration's target-scale (bridge) runs, for a diagnosis at that scale "
                "(0 = abrupt, as at the calibration's scale)")
      ->capture_default_str();
  c->add_option("--packing-seeds", pseeds, "packing seeds of the model's curves")
      ->capture_default_str();
  c->add_option("--noise-seeds", nseeds, "other packing seeds: the noise floor")
      ->capture_default_str();
  c->add_option("--fingerprint-scale", o.fingerprint_scale,
                "multi-fidelity: the fingerprints (free parameters' Jacobian, candidates' "
                "responses, chaos probe) from runs at this coarser scale, the residuals and the "
                "noise at --scale (0 = all at --scale)")
      ->capture_default_str();
  c->add_option_function<std::string>(
      "--fingerprint-seeds",
      [&o](const std::string& t) { o.fingerprint_seeds = SeedList(t, "--fingerprint-seeds"); },
      "with --fingerprint-scale: packing seeds the cheap fingerprints are averaged over "
      "(default: the first noise seed)");
  c->add_option("--alpha", o.alpha, "significance of the score test")->capture_default_str();
  c->add_option("--detection-power", o.detection_power,
                "power of the detection limits (the smallest strength detected at --alpha)")
      ->capture_default_str();
  c->add_option("--max-effects", o.max_effects, "effects added at most")->capture_default_str();
  c->add_option("--refit-candidates", o.refit_candidates,
                "significant candidates refitted at each model step, best-ranked first; the "
                "step takes the lowest BIC (1 = the best-ranked only)")
      ->capture_default_str();
  c->add_option("--flagged-refit-candidates", o.flagged_refit_candidates,
                "when the calibration left parameters at a bound or implausible, admissible "
                "candidates refitted at the first step, significant or not (0 = as "
                "--refit-candidates)")
      ->capture_default_str();
  c->add_option("--ceres-iterations", o.ceres_iterations, "LM iterations of each refit")
      ->capture_default_str();
  c->add_option("--refit-polish", o.polish_iterations,
                "LM iterations with finite-difference Jacobians at the refit's own point "
                "after each refit (n + 1 batches each; 0 = none)")
      ->capture_default_str();
  c->add_option("--profile-points", o.profile_points,
                "runs of the refitted effect at this many more strengths over its range (one "
                "batch) for its interval from the profile; 0 = the linearised s.e. only")
      ->capture_default_str();
  c->add_option("--profile-refits", o.profile_refits,
                "batches of damped Gauss-Newton steps of the other free parameters at the "
                "profile's strengths its interval excludes while the others are off their "
                "best there; 0 = their first-order move only")
      ->capture_default_str();
  c->add_option("--interval-level", o.interval_level,
                "level of the refitted effect's interval (0.5-1)")
      ->capture_default_str();
  c->add_option("--min-signal-to-chaos", o.min_signal_to_chaos,
                "a candidate is tested only if its fingerprint is this many times the "
                "divergence of a 1e-9 move (rms); 0 = no screen")
      ->capture_default_str();
  c->add_option("--prescreen-signal-to-chaos", o.prescreen_signal_to_chaos,
                "each candidate runs first on the tests at the middle sigma3; under this many "
                "times the 1e-9 move's divergence there it is not run on the others; 0 = no "
                "pre-screen")
      ->capture_default_str();
  c->add_flag("!--no-volumetric", o.use_volumetric,
              "compare q only, also where the recordings carry the volumetric strain");
  c->add_flag("!--no-linearised-fingerprints", o.linearised_boundary,
              "finite differences (a second run each) for membrane_restraint and "
              "undrained_pore_pressure too, instead of their response linearised from the "
              "base run");
  c->add_flag("!--no-null-refit", o.null_refit,
              "judge a candidate's refit against the start only, not also against the same "
              "refit without it (halves the model step's cost)");
  c->add_option_function<std::string>(
      "--interval",
      [&o](const std::string& t) {
        for (const auto& n : NameList(t)) o.intervals.push_back(n);
      },
      "parameters whose 95% interval at the calibrated point to report, from their profile "
      "(comma-separated, repeatable): free ones (clay.friction) or effect.NAME.PARAM of an "
      "effect on in --params");
  c->add_option("--null-refit-rounds", o.null_refit_rounds,
                "repeat the refit without a further effect from its own end while a round "
                "lowers BIC by 2 or more, up to this many rounds (an unconverged calibration "
                "is finished before candidates are judged against it)")
      ->capture_default_str();
  c->add_flag("!--no-hold", o.hold_implausible,
              "when nothing is found, do not diagnose again with the free parameters outside "
              "their plausible range held at a plausible value");
  c->add_option_function<std::string>(
      "--next-tests",
      [&o](const std::string& t) {
        o.next_tests = t == "none" ? std::vector<std::string>{} : NameList(t);
      },
      "further lab tests the advice may recommend when the top two explanations are not "
      "separated, comma-separated: volume_change, sigma3, reinforced (default: "
      "all); none = no advice");
  c->add_option("--reveal-candidates", o.reveal_candidates,
                "candidates these recordings cannot see for which the further tests are "
                "simulated to say which would show them, largest response first (0 = none)")
      ->capture_default_str();
  c->add_option_function<std::string>(
      "--hold-out", [&o](const std::string& t) { o.hold_out = NameList(t); },
      "cross-validate: recordings the free parameters are not fitted to, comma-separated: "
      "sigma3=KPA, layers=N, volumetric; the mismatch is located and tested on them as "
      "errors of the fit to the others' prediction (calibrate without them too: demcal "
      "calibrate --hold-out)");
  c->add_flag("--resume", o.resume, "continue the journal in --out");
  c->add_flag("--retry-failed", o.retry_failed,
              "with --resume: run again the runs the journal records as failed");
  c->add_option("--workers", o.workers, "runs at once; 0 = all cores")->capture_default_str();
  c->add_option("--cache", o.cache_dir, "folder of cached packings");
  c->add_flag("--quiet", o.quiet, "no progress on stderr");
  c->add_flag("--no-plots", no_plots, "JSON and Markdown only, no figures");
}

}  // namespace demcal
