#include "spa/geometry/emd_json.h"

#include "spa/core/error.h"

namespace spa::geometry {

// The options' JSON keys (core/json.h SPA_JSON_*).
#define SPA_EMD_FIELDS(X)                                                                       \
  X(method) X(cost) X(eps_start) X(eps_final) X(eps_factor) X(candidates) X(certificate_slack) \
  X(list_growth) X(max_bids_per_point) X(keep_happy) X(msn_eps) X(msn_iterations)

EmdOptions emd_options_from_json(const Json& j, EmdOptions o) {
  SPA_CHECK(j.is_object(), "emd options must be a JSON object, got {}", j.dump());
  check_json_keys(j, SPA_JSON_KEYS(SPA_EMD_FIELDS), "config 'emd'");
  SPA_JSON_READ(SPA_EMD_FIELDS, j, o, "config 'emd'");
  return o;
}

}  // namespace spa::geometry
