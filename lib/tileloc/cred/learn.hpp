#pragma once
// Applying and learning the credibility test (thesis sections 5.3-5.4).
//
// apply: a record with a "match" object gains a "cred" object (credibility.hpp).
// learn: measurements with known true poses are labelled good or bad by their true error; per axis
// the thresholds (rms_max, mse_max and, when the records carry them, contrast_min and, for x and
// y, rival_max) are chosen so that NO bad measurement of the training set is trusted while as
// many good ones as possible are, then widened into the gap towards the nearest bad values by a
// safety margin; the trusted variances are the mean squared error of the good, trusted
// measurements. Theta is learned first; x and y are learned on the measurements whose
// theta is trusted (they need it anyway). Tracked measurements (tilematch's tracking mode: a
// prior with a covariance, so the prior gate applies) get thresholds of their own, learned on them
// alone, which need not separate the failures that the gate rejects.
#include <array>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "tileloc/cred/credibility.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

enum CredAxisIndex : int { kAxisX = 0, kAxisY = 1, kAxisTheta = 2 };
inline constexpr std::array<const char*, 3> kCredAxisNames = {"x", "y", "theta"};

// ---- learning ------------------------------------------------------------------------------

struct LabelOptions {
  double good_x = 0.5 * kInch;        // m: |x error| <= this is good
  double good_y = 0.5 * kInch;        // m
  double good_theta = deg2rad(0.5);   // rad
  // Bad when the error exceeds these (NaN = the good tolerance). Errors between the two are
  // "marginal": left out of the threshold search (neither good nor bad), counted apart.
  double bad_x = std::numeric_limits<double>::quiet_NaN();
  double bad_y = std::numeric_limits<double>::quiet_NaN();
  double bad_theta = std::numeric_limits<double>::quiet_NaN();
  bool world_error = false;           // false: errors modulo the tile period (and the grid's
                                      // heading symmetry), which is what the confidence functions
                                      // see; true: plain world errors (alias errors count as bad)
  TileGrid grid;
};

struct CredSample {
  Where where;
  long long frame = -1;
  bool ok = false;        // match ok with confidence functions (else never trusted, neither good
                          // nor bad, not learned on; counted as "no_result")
  std::array<double, 3> rms{}, mse{};   // per axis (x, y, theta); NaN when absent
  std::array<double, 3> contrast{};      // grid-line contrast per axis (theta: the smaller); NaN when absent
  std::array<double, 3> polarity{};      // oriented_polarity() with the scoring params' grout; NaN when absent
  std::array<double, 3> rival{};         // rival peak (x, y; NaN for theta and when absent), looked
                                         // for as tilecred does: within the prior's reach when the
                                         // prior has a covariance (rival_window())
  std::array<double, 3> rival_full{};    // the same over the whole tile period
  std::array<double, 3> sigma{};         // the fit's standard error per axis; NaN when absent
  bool photometric = false;              // sigma is the photometric refinement's
  // x, y: the family's photometric grout depth (match.photometric.depth_x/y, for the grout-depth
  // tests); NaN when the refinement did not succeed
  std::array<double, 2> depth{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  // The depths as the grout-depth tests read them (LineEvidence with depth_x/y only).
  LineEvidence depth_evidence() const {
    LineEvidence e;
    e.depth_x = depth[0], e.depth_y = depth[1];
    return e;
  }
  std::array<double, 3> est{}, truth{};  // world pose estimate and truth
  std::array<double, 3> err{};           // labelling error (mod-space unless world_error)
  std::array<double, 3> world_err{};     // plain world error (theta wrapped to [-pi, pi))
  std::array<bool, 3> good{};
  std::array<bool, 3> bad{};             // error beyond the bad tolerance (neither = marginal)
  std::optional<std::array<double, 3>> correlation;  // the fit's error correlations (xy, xtheta, ytheta)
  std::optional<PriorWithCovariance> prior;  // a tracked match's prior and its covariance
};

// Builds a sample from a record with "match" and its true pose; the credibility values are
// computed with the baselines of `scoring` (thresholds unused).
CredSample make_sample(const Json& rec, const Where& w, const Pose2& truth, const LabelOptions& opt,
                       const CredibilityParams& scoring = CredibilityParams{});

struct LearnOptions {
  LabelOptions label;
  double margin = 0.5;     // fraction of the gap between the last trusted good value and the
                           // nearest bad value that the threshold moves into (0 = tight)
  size_t min_variance_samples = 5;  // fewer good trusted: keep base.variance
  CredibilityParams base;  // variances used when they cannot be estimated; baselines (must be the
                           // ones the samples were scored with)
  bool use_contrast = true;  // learn contrast_min too (off, or no sample with a contrast: 0)
  bool use_rival = true;     // learn rival_max too for x and y (off: 1)
  bool use_polarity = true;  // learn polarity_min too (off, or no sample with a polarity: -1)
  // polarity_min is at least this quantile of the good samples' polarities (0: no floor): a
  // family whose edges disagree with the floor's grout more than nearly every good training
  // measurement does is not trusted, even when no training bad lies there (the wrong fits a
  // training set lacks: tape, a wall).
  double polarity_quantile = 0.005;
  // depth_min (CredibilityParams) is learned as depth_fraction times the median grout depth of
  // the good measurements (each family's depth where its axis is good), when there are at least
  // min_depth_samples of them; else, or with depth_fraction 0, the base's depth_min is kept. It is
  // a floor under the floor's usual grout, not a search against the bads: the other thresholds
  // are searched without it, so that they still hold on matches the refinement did not measure.
  // The median, not a low quantile: a good family with its lines half under a wall is as shallow
  // as a wrong one, and the median does not follow a few of them. Why 0.65: doc/design.md. A
  // floor whose grout depth varies more needs less (the report's good_below counts the good
  // depths the bound cuts).
  double depth_fraction = 0.65;
  size_t min_depth_samples = 20;
  bool scaled_variance = true;  // learn variance_scale too (off, or a good trusted sample without
                                // a sigma: 0, the constant variance only)
  bool fit_variance_exponents = true;  // and the variance model's exponents of sigma and contrast
                                       // (off: 2 and 0, a scale of sigma^2)
  // Thresholds of their own for the tracked samples (a prior with a covariance), when there are
  // at least min_tracked_samples of them with a result; off: one set of thresholds for all.
  bool learn_tracked = true;
  size_t min_tracked_samples = 30;
};

struct AxisLearnStats {
  size_t samples = 0;          // all records
  size_t learn_samples = 0;    // used for this axis (ok; for x/y also theta trusted)
  size_t learn_good = 0;       // goods among them
  size_t good = 0, bad = 0;    // labels over the samples with a result (ok matches)
  size_t marginal = 0;         // between the good and the bad tolerance
  size_t trusted_good = 0, trusted_bad = 0, untrusted_good = 0, untrusted_bad = 0;
  size_t trusted_marginal = 0, untrusted_marginal = 0;
  size_t gated_good = 0;       // goods that passed the thresholds and were untrusted by the prior gate
  size_t alias_errors = 0;     // trusted with a world error beyond the tolerance (mod-space labels)
  size_t lost_good = 0;        // learn-set goods that no threshold pair could trust
  bool rms_separates = false;  // a threshold on rms alone separates good from bad
  bool mse_separates = false;
  bool separable = false;      // the rule trusts every good and no bad
  bool contrast_used = false;  // contrast_min > 0 was learned
  double good_contrast_min = 0, bad_contrast_max = 0;  // NaN when none (or no contrasts)
  bool rival_used = false;     // rival_max < 1 was learned
  double good_rival_max = 0, bad_rival_min = 0;        // NaN when none
  bool polarity_used = false;  // polarity_min > -1 was learned
  double good_polarity_min = 0, bad_polarity_max = 0;  // NaN when none
  double good_rms_max = 0, bad_rms_min = 0, good_mse_max = 0, bad_mse_min = 0;  // NaN when none
  // errors of the good trusted measurements (labelling error)
  size_t variance_samples = 0;
  double err_mean = 0, err_std = 0, err_rms = 0;
  bool variance_estimated = false;
  double sigma_rms = std::numeric_limits<double>::quiet_NaN();  // of the fit's sigmas behind variance_scale
  std::vector<std::string> notes;  // human-readable findings (overlap, no bad data, ...)
};

// What learn_credibility found on the grout depths (LearnOptions::depth_fraction).
struct DepthLearnStats {
  bool learned = false;        // depth_min was learned (else the base's was kept)
  size_t good_samples = 0;     // good family depths the quantile is taken over
  size_t bad_samples = 0;      // bad axes (x, y: their family's depth; theta: the deeper) with a depth
  size_t bad_below = 0;        // of those, shallower than the learned depth_min
  size_t good_below = 0;       // good family depths shallower than the learned depth_min
  double good_median = std::numeric_limits<double>::quiet_NaN();  // the goods' median depth
  double good_min = std::numeric_limits<double>::quiet_NaN();     // the goods' shallowest
};

struct LearnResult {
  CredibilityParams params;
  std::array<AxisLearnStats, 3> axes;
  size_t samples = 0, not_ok = 0;
  DepthLearnStats depth;
  std::vector<CredibilityResult> assessed;  // per sample, with the learned params (the prior gate included)
  // The tracked thresholds (params.tracked): learned on the tracked samples alone. Their search
  // leaves a tracked sample's bad axis to the prior gate while the gate, with the learned
  // thresholds and variances, untrusts it; a bad axis that gets through constrains the search.
  size_t tracked_samples = 0;   // ok samples with a prior tight on some axis (CredibilityParams::tight_prior)
  bool tracked_learned = false;  // params.tracked was learned (enough tracked samples)
  bool tracked_loosened = false;  // some tracked thresholds are the axes' own, which were looser
  std::array<AxisLearnStats, 3> tracked_axes;  // the search's findings and the confusion, tracked samples only
  std::array<size_t, 3> left_to_gate{};  // bad tracked axes left out of the search (the gate untrusts them)
  size_t gated = 0;              // samples the prior gate untrusted with the learned params
};

// The core threshold search on one axis: returns {rms_max, mse_max} so that no bad sample has
// rms <= rms_max && mse <= mse_max while the number of good ones that do is maximal; lost_good
// is the number of goods left out. Exposed for tests.
struct ThresholdChoice {
  double rms_max = 0, mse_max = 0;
  double contrast_min = 0;  // the search with contrasts only; 0 = not used
  double rival_max = 1;     // the search with rivals only; 1 = not used
  double polarity_min = -1;  // the search with polarities only; -1 = not used
  size_t trusted_good = 0, lost_good = 0;
};
ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<bool>& good, double margin);
// The same with a lower bound on the contrast and an upper bound on the rival peak as further
// thresholds: the contrasts and rivals of the good samples (thinned to at most 32 quantiles
// each), plus no bound, are tried as the bounds, the (rms, mse) search runs on the samples
// within them, and the pair trusting the most goods wins (ties: the tighter bounds, as tight as
// the goods allow, like the other two). Each bound then moves into the gap towards the nearest
// bad value beyond it by the margin (contrast geometrically, towards 1, the contrast of lines no
// denser than their clutter, when no bad is below; rival linearly, towards 1 when no bad is
// above). As when the thresholds are applied, a NaN contrast fails any contrast bound and a NaN
// rival any rival bound (an empty or all-NaN `contrast` or `rival`: that bound is not used).
ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<double>& contrast, const std::vector<double>& rival,
                                  const std::vector<bool>& good, double margin);
// The same with a lower bound on the oriented edge polarity as a fifth threshold (the goods'
// polarities thinned to at most 12 quantiles, plus no bound, -1); it moves into the gap towards
// the nearest bad value below it linearly, towards 0 (edges that are clutter, not lines) when no
// bad is below. A NaN polarity passes every bound (an empty or all-NaN `polarity`: not used).
// With polarity_quantile > 0 the bound is then raised to at least that quantile of the goods'
// polarities (LearnOptions::polarity_quantile), and the (rms, mse) search runs again within it.
ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<double>& contrast, const std::vector<double>& rival,
                                  const std::vector<double>& polarity, const std::vector<bool>& good, double margin,
                                  double polarity_quantile = 0);

LearnResult learn_credibility(const std::vector<CredSample>& samples, const LearnOptions& opt);

// The report: {"version":1,"samples":..,"not_ok":..,"params":{...},"axes":{"x":{confusion,...}}}.
// The learned thresholds, per-axis confusion and findings as log lines on stderr (tilecred
// learn's summary).
void log_learn_summary(const LearnResult& r);
Json learn_report(const LearnResult& r, const LearnOptions& opt);
// The params file content with provenance ("learned": summary).
Json learned_params_json(const LearnResult& r, const LearnOptions& opt);

// Pictures (SVG, atomic): histograms of each credibility value for good and bad with the chosen
// threshold (hist_<axis>_<rms|mse|contrast|rival|polarity>.svg, contrast and polarity when the
// samples carry them, and hist_depth.svg, the grout depths against depth_min, when some were
// refined; all of them in histograms.svg), scatter of the errors coloured by trusted/untrusted (scatter_x.svg,
// scatter_y.svg, scatter_theta.svg).
void write_learn_plots(const std::filesystem::path& dir, const std::vector<CredSample>& samples,
                       const LearnResult& r, const LearnOptions& opt, int bins = 40);

// Scatter of estimates coloured by trusted/untrusted without ground truth (apply mode):
// estimates_x.svg / estimates_y.svg (world x, y of the estimates coloured by that axis's flag)
// and estimates_theta.svg (heading against record index).
struct EstimatePoint {
  double x = 0, y = 0, theta = 0;
  std::array<bool, 3> trusted{};
};
void write_estimate_plots(const std::filesystem::path& dir, const std::vector<EstimatePoint>& pts);

}  // namespace tileloc
