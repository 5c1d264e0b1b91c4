#include "spa/body/parts.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/log.h"
#include "spa/pipeline/composite_avatar.h"

namespace spa::cli {

int verb_compose(const Args& args) {
  CLI::App app{"Virtual try-on: build a new avatar from BASE with some body parts taken from DONOR. Parts: head, body, "
               "left_arm, right_arm, left_hand, right_hand, left_leg, right_leg.",
               "spa compose"};
  fs::path base, donor, out;
  std::string parts, mode = "points";
  bool force = false;
  app.add_option("--base", base, "Base avatar folder")->required();
  app.add_option("--donor", donor, "Donor avatar folder")->required();
  app.add_option("--parts", parts, "Comma-separated part names taken from the donor")->required();
  app.add_option("--mode", mode, "texture: appearance only; points: points, normals and appearance")
      ->capture_default_str();
  app.add_option("--out", out, "Output folder of the composed avatar: a new or empty folder")->required();
  app.add_flag("--force", force,
               "Replace OUT if it is an earlier composed avatar (a folder with composition.json): the whole folder, "
               "once the new avatar is complete; any other non-empty folder is still refused");
  CommonOptions common;
  add_common_options(app, common);
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  const auto ids = body::parse_part_names(parts);
  pipeline::compose_avatars(base, donor, ids, pipeline::parse_compose_mode(mode), out, force);
  log::info("composed avatar written to {} ({} mode, parts {})", out.string(), mode, parts);
  return 0;
}

}  // namespace spa::cli
