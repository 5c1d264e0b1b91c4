#include "spa/geometry/emd_json.h"

#include "spa/core/error.h"

namespace spa::geometry {

EmdOptions emd_options_from_json(const Json& j, EmdOptions o) {
  SPA_CHECK(j.is_object(), "emd options must be a JSON object, got {}", j.dump());
  check_json_keys(j,
                  {"method", "cost", "eps_start", "eps_final", "eps_factor", "candidates", "certificate_slack",
                   "list_growth", "max_bids_per_point", "keep_happy", "msn_eps", "msn_iterations"},
                  "config 'emd'");
  o.method = json_get(j, "method", o.method);
  o.cost = json_get(j, "cost", o.cost);
  o.eps_start = json_get(j, "eps_start", o.eps_start);
  o.eps_final = json_get(j, "eps_final", o.eps_final);
  o.eps_factor = json_get(j, "eps_factor", o.eps_factor);
  o.candidates = json_get(j, "candidates", o.candidates);
  o.certificate_slack = json_get(j, "certificate_slack", o.certificate_slack);
  o.list_growth = json_get(j, "list_growth", o.list_growth);
  o.max_bids_per_point = json_get(j, "max_bids_per_point", o.max_bids_per_point);
  o.keep_happy = json_get(j, "keep_happy", o.keep_happy);
  o.msn_eps = json_get(j, "msn_eps", o.msn_eps);
  o.msn_iterations = json_get(j, "msn_iterations", o.msn_iterations);
  return o;
}

}  // namespace spa::geometry
