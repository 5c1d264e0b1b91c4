// `spa bench paper`: the structure of the paper's Tables 2 (X-Humans) and 1 (GRAB) and the Table 3
// ablation, on synthetic subjects: our avatar, the posed SMPL-X body (lower bar), the scan points
// through the same mesher (upper bar), and avatars trained without one loss term each.
#include <cstdio>
#include <fstream>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/core/error.h"
#include "spa/core/json.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "spa/io/npz.h"
#include "spa/pipeline/evaluate.h"
#include "spa/synth/synthetic_model.h"
#include "spa/synth/synthetic_subject.h"
#include "spa/train/train_options.h"
#include "spa/train/trainer.h"

namespace spa::bench {
namespace {

struct Variant {
  std::string name;   // row label
  Json config;        // patch over the preset (train_config keys)
  std::string tag;    // avatar folder suffix: "ours" or "ablationN" (stable, so reruns reuse avatars)
  std::string preset; // training preset
  bool baselines = false;  // also report the body and scan-points rows
};

struct Row {
  std::string subject, method;
  double cd[2] = {0, 0}, cdmax[2] = {0, 0}, nc[2] = {0, 0}, iou[2] = {0, 0}, bbox[2] = {0, 0};
  double train_s = 0, infer_s = 0;
};

// Mean of the rows of one method over frames, for All (0) and Hands (1).
Row summarise(const std::vector<pipeline::EvalRow>& rows, const std::string& method, const std::string& subject,
              const std::string& label) {
  Row out;
  out.subject = subject;
  out.method = label;
  int n[2] = {0, 0};
  for (const auto& r : rows) {
    if (r.method != method || (r.region != "all" && r.region != "hands")) continue;
    const int k = r.region == "all" ? 0 : 1;
    out.cd[k] += r.metrics.cd_mm;
    out.cdmax[k] += r.metrics.cd_max_mm;
    out.nc[k] += r.metrics.nc;
    out.iou[k] += r.metrics.iou;
    out.bbox[k] += r.metrics.bbox_iou;
    if (k == 0) out.infer_s += r.seconds;
    ++n[k];
  }
  for (int k = 0; k < 2; ++k) {
    const double d = std::max(1, n[k]);
    out.cd[k] /= d, out.cdmax[k] /= d, out.nc[k] /= d, out.iou[k] /= d, out.bbox[k] /= d;
  }
  out.infer_s /= std::max(1, n[0]);
  return out;
}

}  // namespace

int bench_paper(const Args& args) {
  CLI::App app{"Reproduce the structure of the paper's Tables 1-3 on synthetic subjects.", "spa bench paper"};
  fs::path out = "bench_out/paper";
  std::string preset = "cpu", ablation_preset;
  int frames = 0;
  bool no_ablations = false, quick = false;
  fs::path docs;
  cli::CommonOptions common;
  app.add_option("--out", out, "Working folder (model, subjects, avatars, evaluations)")->capture_default_str();
  app.add_option("--preset", preset, "Training preset of every avatar")->capture_default_str();
  app.add_option("--frames", frames, "Test frames per subject (0 = all)");
  app.add_flag("--no-ablations", no_ablations, "Skip the Table 3 rows (one training run each)");
  app.add_option("--ablation-preset", ablation_preset,
                 "Train the ablation rows at this preset (default: --preset); then an 'ours' row at it too, as "
                 "their reference");
  app.add_flag("--quick", quick, "Tiny subjects and the tiny preset (checks the pipeline, not the method)");
  app.add_option("--write-docs", docs, "Also write the tables to this markdown file (e.g. docs/BENCHMARKS.md)");
  cli::add_common_options(app, common);
  if (auto rc = cli::parse_args(app, args)) return *rc;
  cli::apply_common_options(common);
  if (quick) preset = "tiny";
  if (ablation_preset.empty() || quick) ablation_preset = preset;
  {
    // The working folder is reused (each step is skipped when its output exists), but only one
    // this benchmark made (model.npz, its first file, in it) or a new or empty one.
    std::error_code ec;
    SPA_CHECK(!fs::exists(out, ec) || (fs::is_directory(out, ec) && fs::is_empty(out, ec)) ||
                  fs::exists(out / "model.npz", ec),
              "spa bench paper: output folder '{}' is not empty and is not an earlier spa bench paper folder (no "
              "model.npz); choose a new or empty --out (there is no --force)",
              out.string());
  }
  ensure_writable_dir(out);

  const std::string o = out.string(), model = o + "/model.npz";
  if (!fs::exists(model)) {  // what `spa make-body-model --out MODEL --seed 0` writes
    log::info("bench paper: synthetic body model -> {}", model);
    synth::SyntheticModelOptions mo;
    mo.seed = 0;
    io::write_npz(model, synth::make_synthetic_model(mo));
  }
  struct Subject {
    std::string name, preset;
    uint64_t seed;
    std::string paper_table;
  };
  const std::vector<Subject> subjects = {{"clothed", "clothed", 1, "X-Humans (Table 2)"},
                                         {"minimal", "minimal", 3, "GRAB (Table 1)"}};
  const bool mixed = ablation_preset != preset;
  const auto label = [&](const std::string& name, const std::string& p) { return mixed ? name + " (" + p + ")" : name; };
  std::vector<Variant> variants = {{label("ours", preset), Json::object(), "ours", preset, true}};
  if (!no_ablations) {
    const std::string& ap = ablation_preset;
    if (mixed) variants.push_back({label("ours", ap), Json::object(), "ours", ap, false});
    variants.push_back({label("w/o EMD", ap), Json{{"loss", {{"emd", false}}}}, "ablation1", ap});
    variants.push_back({label("w/o Chamfer", ap), Json{{"loss", {{"chamfer", false}}}}, "ablation2", ap});
    variants.push_back({label("w/o normal", ap), Json{{"loss", {{"normal", false}}}}, "ablation3", ap});
    variants.push_back({label("w/o reg", ap), Json{{"loss", {{"lbs_reg", false}, {"offset_reg", false}}}}, "ablation4", ap});
    // Not an ablation: the EMD term solved by the other assignment solver than the preset's (MSN's,
    // the authors', in demo and paper; our bijective auction in cpu), to tell the solver from the term.
    const bool ours_default = train::TrainOptions::preset_options(ap).emd.value("method", "msn") == "auction";
    if (ours_default)
      variants.push_back({label("EMD by MSN's auction", ap), Json{{"emd", {{"method", "msn"}}}}, "ablation5_msn", ap});
    else
      variants.push_back({label("EMD by our auction", ap), Json{{"emd", {{"method", "auction"}}}}, "ablation5", ap});
  }

  const auto body_model = body::SmplxModel::load(model);
  std::vector<Row> rows;
  for (const auto& s : subjects) {
    const std::string subj = o + "/subjects/" + s.name;
    if (!fs::exists(subj + "/gender.txt")) {
      synth::SubjectOptions so;
      so.preset = s.preset;
      so.seed = s.seed;
      if (quick) so.train_takes = 1, so.test_takes = 1, so.frames = 3, so.test_frames = 2, so.faces = 8000;
      log::info("bench paper: subject '{}' (preset {}, seed {}) -> {}", s.name, s.preset, s.seed, subj);
      synth::make_subject(body_model, model, subj, so);
    }
    const auto subject = data::open_xhumans(subj);
    for (size_t v = 0; v < variants.size(); ++v) {
      const std::string& tag = variants[v].tag;
      const std::string& vp = variants[v].preset;
      const std::string av = o + "/avatars/" + s.name + "_" + vp + "_" + tag;
      if (!fs::exists(av + "/avatar.json")) {  // what `spa train --preset VP [--config CFG]` does
        std::string what = "config";
        if (!variants[v].config.empty()) {
          what = o + "/configs/" + tag + ".json";
          write_json_file(what, variants[v].config);  // the variant's patch, kept for the record
        }
        const auto options = train::TrainOptions::resolve(vp, variants[v].config, what);
        train::TrainRequest req;
        req.subject = subj;
        req.out = av;
        req.model_path = model;
        req.resume = holds_own_output(av, train::train_output_files());  // an interrupted earlier run
        log::info("bench paper: training preset '{}' (seed {}) on {} -> {}", options.preset, options.seed, subj, av);
        const auto result = train::train_avatar(body_model, req, options);
        SPA_CHECK(result.completed, "bench paper: training {} stopped after {} of {} steps", av, result.steps_done,
                  result.steps_total);
      }
      const auto avatar = pipeline::load_avatar_any(av);
      pipeline::EvalOptions eo;
      eo.baselines = variants[v].baselines;
      if (frames > 0) eo.range.last = frames;
      const auto report = pipeline::evaluate_avatar(avatar, body_model, subject, eo);
      pipeline::write_eval_report(report, o + "/eval/" + s.name + "_" + vp + "_" + tag);
      Row r = summarise(report.rows, "avatar", s.name, variants[v].name);
      r.train_s = report.train_seconds;
      rows.push_back(r);
      if (variants[v].baselines) {
        rows.push_back(summarise(report.rows, "smplx", s.name, "SMPL-X body alone (lower bar)"));
        rows.push_back(summarise(report.rows, "scan-points", s.name, "scan points, same mesher (upper bar)"));
      }
    }
  }

  Table t({"subject", "method", "CD all (mm)", "CD-MAX all", "NC all", "IoU all", "bbox-IoU all", "CD hands",
           "CD-MAX hands", "NC hands", "IoU hands", "training", "inference (s/frame)"});
  for (const auto& r : rows)
    t.add({r.subject, r.method, fmt::format("{:.2f}", r.cd[0]), fmt::format("{:.2f}", r.cdmax[0]),
           fmt::format("{:.4f}", r.nc[0]), fmt::format("{:.4f}", r.iou[0]), fmt::format("{:.4f}", r.bbox[0]),
           fmt::format("{:.2f}", r.cd[1]), fmt::format("{:.2f}", r.cdmax[1]), fmt::format("{:.4f}", r.nc[1]),
           fmt::format("{:.4f}", r.iou[1]), r.train_s > 0 ? format_duration(r.train_s) : std::string("-"),
           fmt::format("{:.3f}", r.infer_s)});
  std::string cmd = "spa bench paper";
  for (const auto& a : args) cmd += " " + a;
  std::string md = "Command: `" + cmd + "`  \nMachine: " + machine_line() + "  \nTraining preset: `" + preset + "`" +
                   (mixed ? ", ablations `" + ablation_preset + "`" : std::string()) + "\n\n" +
                   t.markdown() +
                   "\nThe paper's numbers, on real data (not comparable with synthetic subjects; for orientation only):\n\n"
                   "| data set | CD all / hands (mm) | CD-MAX all / hands | NC all / hands | IoU all / hands | training | inference |\n"
                   "|---|---|---|---|---|---|---|\n"
                   "| X-Humans (Table 2) | 4.30 / 4.96 | 44.36 / 20.22 | 0.945 / 0.832 | 0.968 / 0.787 | 10 h | 0.1 s (3090 Ti) |\n"
                   "| GRAB (Table 1) | 0.85 / 0.77 | - | 0.985 / 0.962 | 0.993 / 0.901 | - | - |\n\n"
                   "The paper's IoU is the bounding-box IoU of the authors' code (our bbox-IoU column).\n";
  std::fputs(md.c_str(), stdout);
  write_text_atomic(out / "tables.md", md);
  if (!docs.empty()) {
    // Replace the "paper tables" section of the docs file (up to the next "## " heading).
    std::string text = fs::exists(docs) ? read_file_text(docs) : "";
    const std::string head = "## paper tables (`spa bench paper`)";
    const auto at = text.find(head);
    std::string section = head + "\n\n" + md + "\n";
    if (at == std::string::npos) text += "\n" + section;
    else {
      const auto next = text.find("\n## ", at + head.size());
      text = text.substr(0, at) + section + (next == std::string::npos ? "" : text.substr(next + 1));
    }
    write_text_atomic(docs, text);
  }
  return 0;
}

}  // namespace spa::bench
