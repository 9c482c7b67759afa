#pragma once
// Credibility of a template match (thesis chapter 5): two scalar functions of each confidence
// function (RMS against an ideal spike, intensity-weighted MSE about the chosen peak), the rival
// peak of the offset functions, a value that tilematch measures on the edge points (the grid-line
// contrast, match.cpp), per-axis thresholds on all of them, and the constant variance that a
// trusted axis gets.
//
// Record object written by tilecred (tileloc-records(5)):
//   "cred": {"x": {"rms":r, "mse":m, "contrast":c | null, "polarity":s | null, "rival":q | null,
//                  "rival_window":m | null, "trusted":bool, "variance":m^2 | null,
//                  "innovation":z | null},
//            "y": {...}, "theta": {..., "variance": rad^2 | null},
//            "correlation": {"xy": r, "xtheta": r, "ytheta": r} | null}
// rms/mse are null when they could not be computed (e.g. a match that is not ok and has no
// confidence functions), contrast and polarity when the match carries none. Units: mse in m^2 (x, y) and
// rad^2 (theta); contrast is a ratio of densities.
#include <array>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>

#include "tileloc/match/confidence.hpp"
#include "tileloc/match/evidence.hpp"
#include "tileloc/match/record.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/core/units.hpp"

namespace tileloc {

// Thesis eq. 5.3.1: sqrt((1/N) sum_i ((f_i - g_i) / max f)^2) with g = f at peak_index and 0
// elsewhere. 0 for a perfect spike, -> 1 for a flat function (exactly sqrt((N-1)/N)).
// A function whose maximum is not positive carries no evidence: returns 1.
// Throws std::invalid_argument for an empty function or peak_index out of range.
double credibility_rms(const ConfidenceFunction& f, size_t peak_index);

// Thesis eq. 5.3.4: sum_i f_i (r_i - r*)^2 / sum_i f_i with r* = f.at(peak_index). Distances are
// cyclic (smallest difference modulo f.period) when f.period > 0. Negative values weigh 0.
// Two equal spikes at separation s give s^2 / 2. A function with no positive value is treated
// as flat (uniform weights). Units: the square of the abscissa's unit (assess_axis() scales a
// position function's to a 12 in tile).
double credibility_mse(const ConfidenceFunction& f, size_t peak_index);

// The rival peak: the largest local maximum of f at least min_separation and at most
// max_separation from the peak (cyclic distances when f.period > 0) over the peak's value; 0 when
// there is none, 1 when f has no positive value. A distracter line that won shows as a second
// peak about as high as the grid's; the MSE credibility misses it when both sit on a broad floor
// of background votes.
double credibility_rival(const ConfidenceFunction& f, size_t peak_index, double min_separation,
                         double max_separation = std::numeric_limits<double>::infinity());
// How far from the chosen peak a rival can matter for a match whose prior carries a covariance,
// when the prior gate is on: 2 * gate * sqrt(prior_variance + fit_sigma^2) (m). The gate passes
// the chosen peak only within gate * sqrt(prior + measurement variance) of the prior, and the
// truth lies within about gate * sqrt(prior variance) of it, so a peak further from the chosen one
// than the sum cannot be the truth's without the prior being wrong, which the gate is there to
// notice. A tight prior (a few mm) thus leaves no room for a rival beyond the peak's shoulders
// (kRivalSeparation), where a random prior leaves the whole period. Infinite (the whole period)
// when the gate is off or either value is missing.
double rival_window(double prior_variance, double fit_sigma, double gate);
// The separation credibility_rival() uses for the offset functions: beyond the peak's own
// shoulders (the confidence functions are smoothed over +-18 mm at a 12 in tile by default).
// At a 12 in tile; a function of another period gets tile_length(kRivalSeparation, period)
// (0.098 of its period).
inline constexpr double kRivalSeparation = 0.03;  // m
// Largest |exponent| of the variance model a parameter file may hold.
inline constexpr double kMaxVarianceExponent = 8;

// The default peak: the first index of the maximum value (argmax). Throws for an empty function.
size_t find_peak(const ConfidenceFunction& f);
// The sample nearest to abscissa r (cyclically when f.period > 0).
size_t nearest_index(const ConfidenceFunction& f, double r);

// What is subtracted from a confidence function before it is scored. The thesis scores f as is
// (none); tilematch's functions sit on a floor of background votes that makes even a clean match
// look flat, so the floor can be removed first: min (f - min f) or median (max(0, f - median f)).
enum class CredibilityBaseline { none, min, median };
std::string to_string(CredibilityBaseline b);
// "none", "min", "median"; throws std::invalid_argument otherwise.
CredibilityBaseline parse_baseline(const std::string& s);
ConfidenceFunction subtract_baseline(const ConfidenceFunction& f, CredibilityBaseline b);

// The five thresholds of one axis (its own, or the tracked ones a tight prior brings): trusted when
// rms <= rms_max and mse <= mse_max (both computed after subtracting the baseline) and, when
// contrast_min > 0, the grid-line contrast is at least contrast_min (a match without one is then
// untrusted), and the edge polarity (oriented_polarity()) is at least polarity_min (a match
// without one is not tested: plan-view edge images carry no gradients).
struct AxisThresholds {
  double rms_max = 0.5;
  double mse_max = 1e-3;
  double contrast_min = 0;   // 0 = the contrast is not tested (the thesis's two-value rule)
  double rival_max = 1;      // x, y: the rival peak at most this (1 = not tested; theta: never)
  double polarity_min = -1;  // in [-1, 1]; -1 = the polarity is not tested
};

// Per-axis thresholds (the base), the baseline and the trusted variance's model.
struct AxisCredibilityParams : AxisThresholds {
  double variance = 1e-5;  // m^2 (x, y) or rad^2 (theta)
  CredibilityBaseline baseline = CredibilityBaseline::none;
  // > 0: a trusted axis gets variance_scale * sigma^p * contrast^q (p, q the two exponents),
  // sigma being the fit's own standard error (tilematch's match.refine.sigma_*, in m or rad) and
  // contrast the axis's grid-line contrast, and `variance` only when the match carries no sigma
  // (or, with q != 0, no contrast); 0: always the constant `variance` (the thesis).
  double variance_scale = 0;
  double variance_sigma_exponent = 2;     // p; 2: the variance is proportional to sigma^2
  double variance_contrast_exponent = 0;  // q; 0: the contrast does not enter
  // The model's variance times this when sigma is the photometric refinement's (tilematch's
  // match.photometric.sigma_*), an estimator of its own whose sigma relates to the errors
  // differently from the edge fit's.
  double variance_photometric_factor = 1;
};

// The variance a trusted axis gets: variance_scale * sigma^p * contrast^q (times
// variance_photometric_factor for a photometric sigma) when they are usable, else the constant
// variance; NaN (the axis is not to be trusted) when the model overflows on a huge sigma.
double trusted_variance(const AxisCredibilityParams& p, double sigma, double contrast, bool photometric = false);

AxisThresholds thresholds_of(const AxisCredibilityParams& p);
void set_thresholds(AxisCredibilityParams& p, const AxisThresholds& t);  // the five, nothing else
Json to_json(const AxisThresholds& t);  // {"rms_max", "mse_max", "contrast_min", "rival_max", "polarity_min"}

struct CredibilityParams {
  // Built-in defaults: the thesis variances (x 1e-5 m^2, y 2.25e-6 m^2, theta 0.0009 deg^2 in
  // rad^2) with thresholds and baseline rounded from the shipped share/tileloc/credibility.json
  // (learned by `tilecred learn` on tilesim static/noise/distracter runs). Tools load that file;
  // its learned variances are larger than the thesis's.
  AxisCredibilityParams x{{0.375, 0.0165}, 1.0e-5, CredibilityBaseline::min};
  AxisCredibilityParams y{{0.475, 0.016}, 2.25e-6, CredibilityBaseline::min};
  AxisCredibilityParams theta{{0.76, 7.5e-4}, 0.0009 * (kPi / 180.0) * (kPi / 180.0), CredibilityBaseline::min};
  // The prior gate (apply_prior_gate): a match whose prior carries a covariance (tilematch's
  // tracking mode) loses the trust of every axis when its trusted axes lie more than prior_gate
  // (Mahalanobis distance) from the prior; 0 = off. Matches against a prior without a covariance (the
  // record's own "prior") are never gated.
  double prior_gate = 4.0;
  // The grout-depth balance: where the photometric refinement measured both families' grout
  // dips, x (y) is untrusted when its family's are less than depth_balance_min times as deep as
  // the other family's; 0 = off. Both families are the same grout, so on a pose that puts both on
  // their lines the two depths agree; an offset taken over by a distracter (a tape strip, the
  // foot of a wall) puts its family's profiles beside the grout, and what they find there is
  // shallower. Not learned: `tilecred learn` keeps the value it is given. Why 0.7: doc/design.md.
  double depth_balance_min = 0.7;
  // The grout depth itself (gray levels times mm, as match.photometric.depth_x/y): x (y) is
  // untrusted when its family's dips are shallower than depth_min, theta when both families' are
  // (one family on its grout fixes the heading; 0 = off). A pose that clutter took over on both
  // axes at once (a wall over most of the view) keeps the two depths in balance, but what its
  // profiles find is shallower than the grout's. The depth scales with the floor's grout and the
  // exposure, so it is learned per floor (`tilecred learn`: LearnOptions::depth_fraction of the
  // good measurements' median depth); a match the refinement did not measure passes. An
  // absolute photometric bound: see doc/design.md for where it was chosen and what it costs.
  double depth_min = 0;
  // The floor's grout (the orientation of the edge polarities; "grout" in the file).
  GroutPolarity grout = GroutPolarity::automatic;
  // In the prior gate, a trusted axis's assigned variance counts at most gate_variance_cap times
  // the axis's constant `variance` (gate_variance_bounds()); 0 = no bound. The variance model
  // gives a frame whose fit looks weak (low contrast, few points) a large variance, and a grid
  // taken over by clutter looks weak: with the per-frame variance in it, the gate would widen
  // for exactly the frames most likely to have failed. The filter still gets the per-frame
  // variance.
  double gate_variance_cap = 2.0;
  std::array<double, 3> gate_variance_bounds() const;
  // Thresholds for tracked matches (their prior carries a covariance, so the prior gate applies),
  // x, y, theta: `tilecred learn` learns them on the tracked measurements alone, whose failures
  // the thresholds need not separate when the gate rejects them. Absent: every match is tested
  // against the axes' own thresholds.
  std::optional<std::array<AxisThresholds, 3>> tracked;
  // An axis's tracked thresholds apply only while the prior is tight enough on it for the gate to
  // reject a failure of that axis: x and y while the standard deviations of the prior's x and y
  // are at most tracked_position_std_max (m), theta while its heading's is at most
  // tracked_heading_std_max (rad). A tracker that has just started, or lost its track and
  // widened its prior, has no such protection. `tilecred learn` sets them to the bad tolerance
  // over the gate; infinite = no bound.
  double tracked_position_std_max = std::numeric_limits<double>::infinity();
  double tracked_heading_std_max = std::numeric_limits<double>::infinity();
  // Per axis (x, y, theta), whether a prior with this covariance (row-major x, y, theta) is tight
  // enough for the tracked thresholds.
  std::array<bool, 3> tight_prior(const std::array<double, 9>& prior_cov) const;
  // Per axis, whether the tracked thresholds apply to a match whose prior has this covariance
  // (null: none): there are some and the prior is tight on the axis.
  std::array<bool, 3> tracked_thresholds_apply(const std::array<double, 9>* prior_cov) const;
  // The parameters that apply to a match whose prior has this covariance (null: none): the
  // tracked thresholds in place of the axes' own on the axes where there are any and the prior
  // is tight.
  CredibilityParams for_match(const std::array<double, 9>* prior_cov) const;

  // File format (JSON document, SI units):
  //   {"version":1, "x":{"rms_max":..,"mse_max":..,"contrast_min":..,"rival_max":..,"polarity_min":..,
  //                       "variance":..,"variance_scale":..,"baseline":"none"|"min"|"median"},
  //    "y":{...}, "theta":{...}, optional "prior_gate":z (>= 0), optional "gate_variance_cap":k (>= 0),
  //    optional "grout":"auto"|"dark"|"light",
  //    optional "tracked":{"x":{"rms_max":..,"mse_max":..,"contrast_min":..,"rival_max":..,"polarity_min":..},
  //                        "y":{...}, "theta":{...}, "position_std_max":m, "heading_std_max":rad}
  //                        (a missing threshold: the axis's own; a missing std bound: none),
  //    optional "learned":{...} (provenance written by tilecred learn, ignored on load)}
  // Missing axis fields keep their defaults. Throws InputError / IoError naming the file.
  static CredibilityParams from_json(const Json& doc, const std::string& name = "<params>");
  static CredibilityParams load(const std::string& path);
  Json to_json() const;
  void save(const std::string& path) const;  // atomic
};

struct AxisCredibility {
  double rms = std::numeric_limits<double>::quiet_NaN();  // NaN = not computed (JSON null)
  double mse = std::numeric_limits<double>::quiet_NaN();
  double contrast = std::numeric_limits<double>::quiet_NaN();  // NaN = the match carries none
  double polarity = std::numeric_limits<double>::quiet_NaN();  // oriented_polarity(); NaN = none
  double rival = std::numeric_limits<double>::quiet_NaN();     // offset functions only (x, y)
  // x, y: the family's grout depth over the other family's (LineEvidence); NaN = not measured
  double depth_balance = std::numeric_limits<double>::quiet_NaN();
  // the grout depth the depth_min test uses (LineEvidence::axis_depths()); NaN = not measured
  double depth = std::numeric_limits<double>::quiet_NaN();
  // the farthest a rival was looked for from the peak (rival_window(); m); infinite = the period
  double rival_window = std::numeric_limits<double>::infinity();
  bool trusted = false;
  std::optional<double> variance;  // set only when trusted
  // apply_prior_gate: |measured - prior| / sqrt(prior variance + assigned variance) of an axis
  // that passed the other tests; NaN when there was no prior covariance or the axis was untrusted
  double innovation = std::numeric_limits<double>::quiet_NaN();
};

struct CredibilityResult {
  AxisCredibility x, y, theta;
  // The fit's error correlations (xy, xtheta, ytheta), passed on for a filter to use between the
  // trusted axes; absent when the match carries none.
  std::optional<std::array<double, 3>> correlation;
  // apply_prior_gate: the Mahalanobis distance of the innovations of the axes that passed the
  // other tests; NaN when not computed
  double prior_distance = std::numeric_limits<double>::quiet_NaN();
  bool prior_gated = false;  // apply_prior_gate untrusted every axis (prior_distance > the gate)
};

// The grout-depth tests of a scored match (CredibilityParams::depth_balance_min and depth_min):
// fills in each axis's depth_balance and depth and untrusts (variance cleared) the axes that
// fail; a depth that was not measured passes. x and y are not made to follow theta here.
void apply_depth_tests(CredibilityResult& r, const LineEvidence& evidence, const CredibilityParams& params);

// Whether the values pass an axis's thresholds (NaN rms or mse never passes; NaN contrast passes
// only when contrast_min is 0, NaN rival only when rival_max is 1; NaN polarity always passes).
bool passes_thresholds(double rms, double mse, double contrast, double rival, double polarity,
                       const AxisThresholds& p);
// The trust rule, one place for applying (assess_credibility) and learning (tilecred learn): an
// axis of an ok match is trusted when its scores (the axes' rms, mse, contrast, rival and polarity,
// already filled in) pass its thresholds (passes_thresholds) and the grout-depth tests
// (apply_depth_tests); x and y only with a trusted theta. Clears the variance of every untrusted
// axis and sets no other.
void apply_trust_rule(CredibilityResult& r, const LineEvidence& evidence, const CredibilityParams& params, bool ok = true);

// rival_window() of x and y, and an infinite one for theta (it has no rival), for a match whose
// prior has this covariance (row-major x, y, theta; null: none, every window infinite) and these
// fit sigmas.
std::array<double, 3> rival_windows(const std::array<double, 9>* prior_cov, const FitUncertainty& fit, double gate);

// Scores one axis with its own thresholds and baseline (no dependency on theta); peak = argmax.
// A rival counts only within rival_window of the peak (infinite: anywhere in the period).
// polarity: the axis's oriented polarity (NaN: none).
AxisCredibility assess_axis(const ConfidenceFunction& f, double contrast, const AxisCredibilityParams& p,
                            double rival_window = std::numeric_limits<double>::infinity(),
                            double polarity = std::numeric_limits<double>::quiet_NaN());
AxisCredibility assess_axis(const ConfidenceFunction& f, size_t peak_index, double contrast,
                            const AxisCredibilityParams& p,
                            double rival_window = std::numeric_limits<double>::infinity(),
                            double polarity = std::numeric_limits<double>::quiet_NaN());

// All three axes; x and y are trusted only when theta is trusted too. Peaks = argmax. The
// trusted variances are trusted_variance() of each axis's sigma and contrast. With the covariance
// of the match's prior (row-major x, y, theta), the rivals of x and y are looked for within
// rival_window() of the prior's variance on that axis, the fit's sigma and params.prior_gate.
CredibilityResult assess_credibility(const ConfidenceFunction& theta, const ConfidenceFunction& x,
                                     const ConfidenceFunction& y, const LineEvidence& evidence,
                                     const CredibilityParams& params, const FitUncertainty& fit = FitUncertainty{},
                                     const std::array<double, 9>* prior_cov = nullptr);

// The prior gate: for each axis trusted by the other tests, innovation = |measured - prior|
// (heading wrapped) / sqrt(prior variance + the axis's assigned variance, at most
// max_variance[axis]); prior_distance = the Mahalanobis distance of those axes' innovations
// jointly (prior covariance + measurement covariance with its correlations, the variances bounded
// alike). When it exceeds `gate`, every axis becomes untrusted. A measurement that jumps away from
// where the odometry says the robot is, by more than both uncertainties allow, is a grid that
// clutter has taken over (tilecred(1) CAVEATS), which the credibility functions alone cannot see.
// gate <= 0: innovations are filled in, nothing is gated. The assigned variances themselves are
// left as they are.
void apply_prior_gate(CredibilityResult& r, const Pose2& measured, const PriorWithCovariance& prior, double gate,
                      const std::array<double, 3>& max_variance = {std::numeric_limits<double>::infinity(),
                                                                   std::numeric_limits<double>::infinity(),
                                                                   std::numeric_limits<double>::infinity()});
// The same with the parameters' gate and bounds (prior_gate, gate_variance_bounds()).
void apply_prior_gate(CredibilityResult& r, const Pose2& measured, const PriorWithCovariance& prior,
                      const CredibilityParams& params);

// The test tilecred applies to a record and tilematch's tracker to a match: assess_credibility()
// with the thresholds for_match() picks for the prior's covariance and the rival windows of that
// prior, then, for a measured pose (null: the match has no result) against a prior with a
// covariance, the prior gate with the parameters' gate and bounds.
CredibilityResult assess_against_prior(const ConfidenceFunction& theta, const ConfidenceFunction& x,
                                       const ConfidenceFunction& y, const LineEvidence& evidence,
                                       const FitUncertainty& fit, const CredibilityParams& params,
                                       const std::optional<PriorWithCovariance>& prior, const Pose2* measured);

// The covariance between axes a and b (0, 1, 2 = x, y, theta) of a measurement with these
// variances and error correlations (xy, xtheta, ytheta): the variance on the diagonal,
// rho_ab sqrt(var_a var_b) off it.
double axis_covariance(const std::array<double, 3>& variance, const std::array<double, 3>& correlation, int a, int b);

// The covariance of a measurement's trusted axes (row-major x, y, theta): the assigned
// variances on the diagonal (0 for an untrusted axis) and rho_ab sqrt(var_a var_b) between two
// trusted axes (0 without correlations).
std::array<double, 9> measurement_covariance(const CredibilityResult& r);

// Scores one record: not ok -> all axes untrusted (rms/mse still reported when the confidence
// functions are present); a prior with a covariance -> the prior gate (apply_prior_gate).
CredibilityResult assess_match(const MatchView& m, const CredibilityParams& p);

// Adds (or replaces in place) rec["cred"]. Returns the result.
CredibilityResult add_cred(Json& rec, const Where& w, const CredibilityParams& p);

// Whether a credibility result trusts the whole pose: true when x, y
// and theta are all trusted (x and y need a trusted theta anyway).
bool match_trusted(const CredibilityResult& c);

// A result with every axis untrusted and no values (a match that is not ok).
CredibilityResult untrusted_credibility();

// The "cred" record object (variance null when untrusted, rms/mse null when NaN).
Json to_json(const CredibilityResult& r);
Json to_json(const AxisCredibility& a);

}  // namespace tileloc
