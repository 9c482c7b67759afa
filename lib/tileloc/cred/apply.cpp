#include "tileloc/cred/apply.hpp"

#include "tileloc/core/errors.hpp"

namespace tileloc {

CredApplyStats apply_credibility(const std::string& input, RecordWriter& out, const CredibilityParams& params,
                                 const RecordInputOptions& in, bool keep_points) {
  CredApplyStats st;
  st.skipped = for_each_record({input}, in, [&](Json& rec, const Where& w) {
    const MatchView m = read_match(rec, w);
    require_frame_id(rec, w);  // frame and t are checked where they are read
    const CredibilityResult r = assess_match(m, params);
    rec["cred"] = to_json(r);
    out.write(rec);
    ++st.records;
    if (!m.ok) ++st.no_result;
    st.trusted[kAxisX] += r.x.trusted;
    st.trusted[kAxisY] += r.y.trusted;
    st.trusted[kAxisTheta] += r.theta.trusted;
    st.gated += r.prior_gated;
    const std::array<bool, 3> t = params.tracked_thresholds_apply(m.prior ? &m.prior->cov : nullptr);
    st.tracked += t[0] || t[1] || t[2];
    if (keep_points && m.ok)
      st.points.push_back({m.pose.x, m.pose.y, m.pose.theta, {r.x.trusted, r.y.trusted, r.theta.trusted}});
  });
  return st;
}

std::vector<CredSample> read_labelled_samples(const std::vector<std::string>& inputs, const RecordInputOptions& in,
                                              const std::map<long long, Pose2>& truth, const std::optional<Pose2>& fixed,
                                              const std::string& truth_name, const LabelOptions& label,
                                              const CredibilityParams& scoring) {
  std::vector<CredSample> samples;
  for_each_record(inputs, in, [&](Json& rec, const Where& w) {
    Pose2 t;
    if (fixed) {
      t = *fixed;
    } else {
      const long long f = require_int(rec, "frame", w);
      auto it = truth.find(f);
      if (it == truth.end())
        throw_field_error(w, "frame", "frame " + std::to_string(f) + " is not in the truth file " + truth_name);
      t = it->second;
    }
    samples.push_back(make_sample(rec, w, t, label, scoring));
  });
  return samples;
}

}  // namespace tileloc
