#include "spa/train/trainer.h"

#include <algorithm>
#include <cmath>
#include <chrono>
#include <numeric>
#include <optional>
#include <random>

#include <unistd.h>

#include "spa/nn/module_io.h"
#include "spa/avatar/body_skinning.h"
#include "spa/avatar/pose_avatar.h"
#include "spa/avatar/semantic_samples.h"
#include "spa/avatar/skinning.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/core/progress.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/regions.h"
#include "spa/dist/gradient_sync.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/data/xhumans.h"
#include "spa/geometry/emd.h"
#include "spa/geometry/emd_json.h"
#include "spa/geometry/open_boundary.h"
#include "spa/geometry/knn.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "spa/losses/chamfer.h"
#include "spa/train/checkpoint.h"
#include "spa/train/garment_coupling.h"
#include "spa/train/garment_prior.h"
#include "spa/train/garment_skinning_fit.h"
#include "spa/train/loss_log.h"

namespace spa::train {
namespace {

using avatar::Avatar;

// Deterministic per-step seeds: every random choice is a function of (seed, stage, step, item),
// so a resumed run draws exactly what the uninterrupted run would have drawn.
uint64_t mix(uint64_t a, uint64_t b) {
  uint64_t z = a + 0x9e3779b97f4a7c15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
uint64_t seed_of(uint64_t seed, int stage, int64_t step, int64_t item = 0) {
  return mix(mix(mix(seed, static_cast<uint64_t>(stage)), static_cast<uint64_t>(step)), static_cast<uint64_t>(item));
}

enum Stage { kStage0 = 0, kGeometry = 1, kSemantic = 2, kAutoencoder = 3, kAppearance = 4, kNumStages = 5 };
const char* stage_name(int s) {
  static const char* names[] = {"stage0", "geometry", "semantic", "autoencoder", "appearance"};
  return names[s];
}

// One training frame, prepared once: the scan with translation removed (pose space), DeltaNet's
// condition, the bones from template to this pose, and the posed body for region labels.
struct FrameData {
  std::string name;
  Mesh scan;             // pose space (transl subtracted)
  torch::Tensor cond;    // [C]
  torch::Tensor bones;   // [J,4,4] A_target A_template^-1
  MatX3f smplx;          // [V,3] posed body model (transl removed) for region labels
  std::vector<float> face_weights;  // [F] region sampling weights of the scan (empty: by area)
  std::unique_ptr<geometry::OpenBoundaryQuery> holes;  // the scan's open boundary (scan_holes)
  avatar::CorrectiveField correctives;  // [1,V,3] each: the body's pose correctives (body_correctives)
};

torch::Tensor to_t(const MatX3f& m) { return to_tensor(m); }

// Frame order: epoch-wise permutations, so every frame is seen once per epoch (paper: epochs).
std::vector<int> batch_frames(uint64_t seed, int stage, int64_t step, int64_t batch, int num_frames) {
  std::vector<int> out;
  for (int64_t b = 0; b < batch; ++b) {
    const int64_t k = step * batch + b;
    const int64_t epoch = k / num_frames;
    std::vector<int> perm(num_frames);
    std::iota(perm.begin(), perm.end(), 0);
    std::mt19937_64 rng(seed_of(seed, 100 + stage, epoch));
    for (int i = num_frames - 1; i > 0; --i) std::swap(perm[i], perm[rng() % static_cast<uint64_t>(i + 1)]);
    out.push_back(perm[k % num_frames]);
  }
  return out;
}

struct ScanBatch {
  torch::Tensor points, normals, colors;  // [B,M,3]
  torch::Tensor regions;                  // [B,M] int64
};

class Trainer {
 public:
  Trainer(const body::SmplxModel& model, const TrainRequest& req, const TrainOptions& o)
      : model_(model), req_(req), o_(o), group_(req.group ? req.group : dist::ProcessGroup::single()) {}

  TrainResult run();

 private:
  void prepare();
  void build_networks();
  int64_t stage_steps(int stage) const;
  // Step bodies return the loss terms to log.
  LossRow step_stage0(torch::optim::Optimizer& opt);
  LossRow step_geometry(torch::optim::Optimizer& opt, int64_t step);
  LossRow step_semantic(torch::optim::Optimizer& opt, int64_t step);
  LossRow step_autoencoder(torch::optim::Optimizer& opt, int64_t step);
  LossRow step_appearance(torch::optim::Optimizer& opt, int64_t step);
  void begin_stage(int stage);  // state a stage needs before its first step
  void end_stage(int stage);    // results a stage leaves for the next
  std::unique_ptr<torch::optim::Optimizer> make_optimizer(int stage);
  // `first`: the global batch index of frames[0], so that a rank's shard draws exactly the
  // samples the whole batch would draw for those items in one process.
  ScanBatch sample_scans(const std::vector<int>& frames, int64_t m, uint64_t seed, bool regions, int64_t first = 0);
  // Data parallel (no-ops in one process): this rank's part of a global batch of n; the
  // shard-weighted all-reduce of the step's gradients (when `learn`) and loss terms; rank 0's
  // parameters and learned tensors on every rank.
  dist::Shard shard(int64_t n) const { return dist::shard_of(n, group_->rank(), group_->size()); }
  void sync_step(torch::optim::Optimizer& opt, bool learn, int64_t local, int64_t global, LossRow& row, int stage,
                 int64_t step);
  void broadcast_state(const std::string& what);
  bool lead() const { return group_->lead(); }
  void prepare_hand_priors();
  void couple_garment_to_limbs();
  void fit_garment_weights();
  void resolve_auto_hand_skinning(const VecXi& scan_regions, const MatX3f& body_vertices);
  torch::Tensor lbs_reg_loss();
  // [B,N] 0 where a posed point lies beyond its frame's scan holes (scan_holes), else 1.
  torch::Tensor scan_partner_mask(const std::vector<int>& frames, const torch::Tensor& posed);
  // The frames' corrective fields stacked: [B,V,3] each (body_correctives).
  avatar::CorrectiveField frame_correctives(const std::vector<int>& frames) const;
  torch::Tensor garment_surface_loss(const geometry::SurfaceSamples& ts, const torch::Tensor& x,
                                     const torch::Tensor& posed);
  CheckpointState snapshot(int stage, int64_t step, torch::optim::Optimizer* opt);
  std::map<std::string, torch::nn::Module*> modules() {
    return {{"delta_net", delta_.get()}, {"lbs_net", lbs_.get()}, {"encoder", encoder_.get()},
            {"decoder", decoder_.get()}};
  }
  void restore(const CheckpointState& s);
  Avatar make_avatar() const;

  const body::SmplxModel& model_;
  TrainRequest req_;
  TrainOptions o_;
  std::shared_ptr<dist::ProcessGroup> group_;
  std::string subject_desc_;

  // data
  std::vector<FrameData> frames_;
  Mesh template_scan_;          // template space
  torch::Tensor template_params_body_pose_;  // [63]
  torch::Tensor A_template_;    // [J,4,4]
  torch::Tensor mean_betas_;    // [nb]
  torch::Tensor template_expr_; // [ne]
  torch::Tensor smplx_template_;  // [V,3] body model in the template pose (template space)
  avatar::BodyAnchors scan_anchors_;  // body_correctives: the template scan's vertices on the body
  torch::Tensor smplx_weights_;   // [V,J]
  std::vector<int> vertex_regions_;
  std::array<float, 5> region_w_{}, region_n_{};
  std::array<float, data::kNumRegions> region_density_{};  // sampling weight per region (hand_density)
  torch::Tensor lbs_vertex_w_;               // [V] LBS-regulariser weight per model vertex (hand_lbs_reg); undefined: 1
  std::vector<float> template_offset_w_;     // [F] offset-regulariser weight per template-scan face (hand_offset_reg)
  std::vector<uint8_t> template_hand_face_;  // [Fs] template-scan faces on a hand (hand_skinning / hand_offset_reg)
  // hand_skinning "body": the body model's weights at the template scan's vertices (from the
  // closest point of the posed template body).
  torch::Tensor template_vertex_weights_;    // [Vs,J]
  avatar::FixedSkinning semantic_skinning_;  // the same for the avatar's points (from their body faces)
  const std::vector<float>& template_face_weights() const { return frames_[o_.template_frame].face_weights; }
  GarmentPrior garment_;  // extra points where the template scan is far from the body (may be empty)

  // networks and learned state
  nn::DeltaNetOptions delta_opts_;
  nn::LbsNetOptions lbs_opts_;
  nn::ColorAutoencoderOptions color_opts_;
  geometry::EmdOptions emd_opts_, semantic_emd_opts_;
  nn::DeltaNet delta_{nullptr};
  nn::LbsNet lbs_{nullptr};
  nn::ColorEncoder encoder_{nullptr};
  nn::ColorDecoder decoder_{nullptr};
  avatar::SemanticSamples semantic_;  // face ids, barycentrics, labels, start positions
  torch::Tensor sem_points_;          // [N,3] learnable during the semantic stage
  torch::Tensor sem_normals_, sem_colors_;  // [N,3]
  torch::Tensor features_;            // [N,C] learnable during the appearance stage
  torch::Tensor posed_cache_;         // [F,N,3] semantic points posed to every train frame
  torch::Tensor color_pool_;          // [P,3] scan colours for the autoencoder

  LossLog log_;
  double seconds_before_ = 0;  // training time of earlier runs (resume)
};

int64_t Trainer::stage_steps(int stage) const {
  const double F = static_cast<double>(frames_.size());
  switch (stage) {
    case kStage0: return o_.stage0_steps;
    case kGeometry:
      return o_.geometry_epochs > 0
                 ? static_cast<int64_t>(std::ceil(o_.geometry_epochs * F / static_cast<double>(o_.batch)))
                 : o_.geometry_steps;
    case kSemantic: return o_.semantic_steps;
    case kAutoencoder: return o_.color_autoencoder.empty() ? o_.ae_steps : 0;  // pretrained: skipped
    case kAppearance:
      return o_.appearance_epochs > 0
                 ? static_cast<int64_t>(std::ceil(o_.appearance_epochs * F / static_cast<double>(o_.batch)))
                 : o_.appearance_steps;
  }
  return 0;
}

void Trainer::prepare() {
  data::XHumansOptions xo;
  xo.mesh_format = o_.mesh_format;
  const auto subject = data::open_xhumans(req_.subject, xo);
  SPA_CHECK(!subject.train.empty(), "subject '{}' has no training frames (expected train/<take>/ folders with "
            "meshes and SMPLX fits)", req_.subject.string());
  SPA_CHECK(static_cast<int64_t>(subject.mean_betas.size()) >= model_.num_betas(),
            "subject '{}': mean_shape_smplx.npy has {} betas, the body model '{}' uses {}: the subject and "
            "the model do not match", req_.subject.string(), subject.mean_betas.size(), model_.source(),
            model_.num_betas());
  mean_betas_ = torch::from_blob(const_cast<float*>(subject.mean_betas.data()),
                                 {static_cast<int64_t>(subject.mean_betas.size())}, torch::kFloat32)
                    .slice(0, 0, model_.num_betas())
                    .clone();
  std::vector<data::FrameRef> refs = subject.train;
  if (o_.max_train_frames > 0 && static_cast<int>(refs.size()) > o_.max_train_frames) refs.resize(o_.max_train_frames);
  SPA_CHECK(o_.template_frame >= 0 && o_.template_frame < static_cast<int>(refs.size()),
            "template_frame {} is out of range: the subject has {} training frames", o_.template_frame, refs.size());

  // Load every frame now: a bad scan or fit stops the run before any training time is spent.
  std::vector<data::ScanFrame> loaded;
  {
    Progress prog("load frames", static_cast<int64_t>(refs.size()));
    for (const auto& r : refs) {
      auto f = data::load_frame(r, model_);
      const std::string what = r.mesh.string();
      validate_mesh(f.scan, what);
      SPA_CHECK(f.scan.num_faces() > 0, "{}: the scan has no faces", what);
      SPA_CHECK(f.params.batch() == 1, "{}: expected one SMPL-X parameter set", r.params.string());
      SPA_CHECK(f.params.expression.size(1) == model_.num_expression(),
                "{}: the fit has {} expression coefficients, the body model uses {}", r.params.string(),
                f.params.expression.size(1), model_.num_expression());
      for (const auto& [name, t] : f.params.fields())
        SPA_CHECK(!t->defined() || torch::isfinite(*t).all().item<bool>(), "{}: '{}' has non-finite values",
                  r.params.string(), name);
      loaded.push_back(std::move(f));
      prog.tick();
    }
  }
  subject_desc_ = req_.subject.string();

  // Template frame (docs/METHOD.md section 2): translation removed; bones from the mean betas and the
  // frame's own pose and expression.
  const auto& tf = loaded[o_.template_frame];
  A_template_ = avatar::subject_bone_transforms(model_, tf.params, mean_betas_)[0].contiguous();
  template_expr_ = tf.params.expression[0].to(torch::kFloat32).clone();
  template_params_body_pose_ = tf.params.body_pose[0].to(torch::kFloat32).clone();
  {
    body::SmplxParams p = tf.params;
    p.betas = mean_betas_.unsqueeze(0);
    p.transl = torch::zeros({1, 3});
    smplx_template_ = model_.forward(p).vertices[0].contiguous();
  }
  smplx_weights_ = model_.lbs_weights().to(torch::kFloat32);
  vertex_regions_ = data::smplx_vertex_regions(model_);
  // Part-aware point budgets: hands sampled hand_density times denser, on the scans and on the
  // body model alike, so both sides of the Chamfer / EMD terms keep the same density.
  SPA_CHECK(std::isfinite(o_.hand_density) && o_.hand_density > 0, "hand_density = {} must be positive",
            o_.hand_density);
  region_density_.fill(1.0f);
  region_density_[data::LeftHand] = region_density_[data::RightHand] = static_cast<float>(o_.hand_density);

  for (size_t i = 0; i < loaded.size(); ++i) {
    auto& f = loaded[i];
    FrameData d;
    d.name = f.take + "/" + f.frame_id;
    d.scan = std::move(f.scan);
    const Eigen::RowVector3f t(f.params.transl[0][0].item<float>(), f.params.transl[0][1].item<float>(),
                               f.params.transl[0][2].item<float>());
    d.scan.vertices.rowwise() -= t;
    d.cond = avatar::delta_condition(f.params)[0].clone();
    d.bones = avatar::relative_bone_transforms(avatar::subject_bone_transforms(model_, f.params, mean_betas_),
                                               A_template_)[0].contiguous();
    body::SmplxParams p = f.params;
    p.transl = torch::zeros({1, 3});
    d.smplx = to_matx3f(model_.forward(p).vertices[0]);
    if (o_.body_correctives) d.correctives = avatar::corrective_field(model_, f.params, mean_betas_, A_template_);
    if (o_.hand_density != 1.0)
      d.face_weights = data::region_face_weights(d.scan.faces, data::region_labels(d.scan.vertices, d.smplx, vertex_regions_),
                                                 region_density_);
    frames_.push_back(std::move(d));
  }
  template_scan_ = frames_[o_.template_frame].scan;
  if (o_.body_correctives)
    scan_anchors_ = avatar::anchors_by_distance(template_scan_.vertices, to_matx3f(smplx_template_),
                                                to_matx3i(model_.faces()), avatar::kCorrectiveNear, avatar::kCorrectiveFar);
  if (o_.scan_holes) {
    int64_t open = 0;
    for (auto& f : frames_) {
      f.holes = std::make_unique<geometry::OpenBoundaryQuery>(f.scan.vertices, f.scan.faces);
      open += f.holes->open_edges();
    }
    log::info("scan holes: {:.0f} open edges per scan (mean); avatar points beyond them farther than {} m get no "
              "avatar-to-scan pull", static_cast<double>(open) / static_cast<double>(frames_.size()),
              o_.scan_hole_distance);
  }
  prepare_hand_priors();
  if (o_.garment_density > 0) {
    GarmentOptions go;
    go.density = o_.garment_density;
    go.distance = o_.garment_distance;
    go.sigma = o_.garment_sigma;
    go.min_area = o_.garment_min_area;
    go.skinning = o_.garment_skinning == "fitted" ? "harmonic" : o_.garment_skinning;
    const torch::Tensor wc = smplx_weights_.contiguous();
    const MatXf w = Eigen::Map<const MatXf>(wc.data_ptr<float>(), wc.size(0), wc.size(1));
    garment_ = garment_prior(template_scan_, to_matx3f(smplx_template_), to_matx3i(model_.faces()), w,
                             o_.semantic_points, go, seed_of(o_.seed, kSemantic, -2));
    log::info("garment points: {} on {:.4f} m^2 of the template scan farther than {} m from the body ({:.4f} m^2)",
              garment_.size(), garment_.far_area, go.distance, garment_.body_area);
    if (go.skinning == "harmonic") {
      log::info("garment points: {} of {} take skinning weights interpolated along the garment from those within "
                "{} m of the body", garment_.interpolated, garment_.size(), go.distance + go.anchor_band);
      if (garment_.size() > 0) couple_garment_to_limbs();
      if (garment_.size() > 0 && o_.garment_skinning == "fitted") fit_garment_weights();
    }
  }

  const auto& L = o_.loss;
  for (int r = 0; r < 5; ++r) {
    region_w_[r] = static_cast<float>(L.mode == "ref" ? L.region_chamfer[r] : 1.0);
    region_n_[r] = static_cast<float>(L.mode == "ref" ? L.region_normal[r] : L.w_normal);
  }
}

void Trainer::build_networks() {
  // Network sizes: nn's defaults (the paper's), patched by the preset / config.
  delta_opts_ = nn::DeltaNetOptions::from_json(merge_patch(nn::DeltaNetOptions{}.to_json(), o_.delta_net));
  delta_opts_.cond_in_dim = static_cast<int>(63 + model_.num_expression());
  lbs_opts_ = nn::LbsNetOptions::from_json(merge_patch(nn::LbsNetOptions{}.to_json(), o_.lbs_net));
  color_opts_ = nn::ColorAutoencoderOptions::from_json(merge_patch(nn::ColorAutoencoderOptions{}.to_json(), o_.color));
  emd_opts_ = geometry::emd_options_from_json(o_.emd);
  semantic_emd_opts_ = geometry::emd_options_from_json(merge_patch(o_.emd, o_.semantic_emd_solver));
  torch::manual_seed(o_.seed);
  delta_ = nn::DeltaNet(delta_opts_);
  lbs_ = nn::LbsNet(lbs_opts_, model_.parents());
  encoder_ = nn::ColorEncoder(color_opts_);
  decoder_ = nn::ColorDecoder(color_opts_);
  if (!o_.color_autoencoder.empty()) {
    // A pretrained colour autoencoder (e.g. the color_autoencoder.npz of an earlier run, or one
    // trained on several subjects as (ref) does): the autoencoder stage is skipped.
    const fs::path p = o_.color_autoencoder;
    const auto arrays = io::read_npz(p);
    nn::load_module_state(*encoder_, avatar::module_arrays(arrays, "encoder/"), p.string() + " [encoder]");
    nn::load_module_state(*decoder_, avatar::module_arrays(arrays, "decoder/"), p.string() + " [decoder]");
  }
}

ScanBatch Trainer::sample_scans(const std::vector<int>& frames, int64_t m, uint64_t seed, bool regions, int64_t first) {
  ScanBatch b;
  std::vector<torch::Tensor> P, N, C, R;
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames_[frames[i]];
    auto s = geometry::sample_surface(f.scan, m, mix(seed, static_cast<uint64_t>(first) + i), f.face_weights);
    P.push_back(to_t(s.points));
    N.push_back(to_t(s.normals));
    C.push_back(s.colors.rows() == m ? to_t(s.colors) : torch::full({m, 3}, 0.5f));
    if (regions) {
      const VecXi r = data::region_labels(s.points, f.smplx, vertex_regions_);
      R.push_back(torch::from_blob(const_cast<int32_t*>(r.data()), {m}, torch::kInt32).to(torch::kInt64));
    }
  }
  b.points = torch::stack(P);
  b.normals = torch::stack(N);
  b.colors = torch::stack(C);
  if (regions) b.regions = torch::stack(R);
  return b;
}

// The hands' skinning (hand_skinning) and their weights in the two regularisers (hand_lbs_reg,
// hand_offset_reg). A template-scan face is on a hand when the majority of its corners' nearest
// posed body vertices are, the rule the hand_density sampling uses.
void Trainer::prepare_hand_priors() {
  for (const auto& [name, v] : {std::pair{"hand_lbs_reg", o_.hand_lbs_reg}, std::pair{"hand_offset_reg", o_.hand_offset_reg},
                                std::pair{"bare_hand_distance", o_.bare_hand_distance}})
    SPA_CHECK(std::isfinite(v) && v >= 0, "{} = {} must be a finite number >= 0", name, v);
  SPA_CHECK(o_.hand_skinning == "lbsnet" || o_.hand_skinning == "body" || o_.hand_skinning == "auto",
            "hand_skinning = '{}': valid values are 'lbsnet' (the paper), 'body' (the body model's weights on the "
            "hands) and 'auto' ('body' where the scan's hands are bare)",
            o_.hand_skinning);
  const auto& t = frames_[o_.template_frame];
  VecXi vr;
  if (o_.hand_skinning == "auto" || o_.hand_skinning == "body" || o_.hand_offset_reg != 1.0)
    vr = data::region_labels(template_scan_.vertices, t.smplx, vertex_regions_);
  if (o_.hand_skinning == "auto") resolve_auto_hand_skinning(vr, t.smplx);
  const bool body_skinning = o_.hand_skinning == "body";
  if (body_skinning || o_.hand_offset_reg != 1.0)
    template_hand_face_ = data::hand_face_mask(template_scan_.faces, vr.data(), vr.size(), "the template scan");
  if (body_skinning) template_vertex_weights_ = avatar::closest_body_weights(template_scan_.vertices, t.smplx, model_);
  if (o_.hand_lbs_reg != 1.0) {
    lbs_vertex_w_ = torch::ones({static_cast<int64_t>(vertex_regions_.size())});
    auto a = lbs_vertex_w_.accessor<float, 1>();
    for (size_t v = 0; v < vertex_regions_.size(); ++v)
      if (data::is_hand(vertex_regions_[v])) a[static_cast<int64_t>(v)] = static_cast<float>(o_.hand_lbs_reg);
  }
  if (o_.hand_offset_reg != 1.0) {
    template_offset_w_.resize(template_hand_face_.size());
    for (size_t f = 0; f < template_hand_face_.size(); ++f)
      template_offset_w_[f] = template_hand_face_[f] ? static_cast<float>(o_.hand_offset_reg) : 1.0f;
  }
}

// garment_coupling: the blend of the garment's harmonic and diffused weights, fitted to the
// training scans (-1) or fixed; the avatar's config records the value used.
void Trainer::couple_garment_to_limbs() {
  if (o_.garment_coupling < 0) {
    std::vector<torch::Tensor> bones;
    std::vector<const Mesh*> scans;
    for (const auto& f : frames_) bones.push_back(f.bones), scans.push_back(&f.scan);
    const GarmentCoupling fit = fit_garment_coupling(garment_.positions, garment_.harmonic, garment_.diffused, bones, scans);
    std::string curve;
    for (size_t i = 0; i < fit.betas.size(); i += 4) curve += fmt::format(" {:.2f}: {:.2f}", fit.betas[i], fit.distance_mm[i]);
    log::info("garment coupling: {:.2f} fitted on {} training scans (garment points posed by LBS alone, mean distance "
              "to the scan {:.2f} mm; by coupling{} mm)", fit.beta, scans.size(),
              *std::min_element(fit.distance_mm.begin(), fit.distance_mm.end()), curve);
    o_.garment_coupling = fit.beta;
  }
  if (o_.garment_coupling > 0) couple_garment(garment_, o_.garment_coupling);  // 0: the harmonic weights as they are
}

// garment_skinning "fitted": the coupled harmonic weights refined point by point on the training
// scans (garment_skinning_fit.h), the target LBSNet is regularised to at the garment points.
void Trainer::fit_garment_weights() {
  std::vector<torch::Tensor> bones;
  std::vector<const Mesh*> scans;
  for (const auto& f : frames_) bones.push_back(f.bones), scans.push_back(&f.scan);
  auto as_mat = [](const torch::Tensor& t) {
    const torch::Tensor c = t.to(torch::kCPU, torch::kFloat32).contiguous();
    return MatXf(Eigen::Map<const MatXf>(c.data_ptr<float>(), c.size(0), c.size(1)));
  };
  const auto t0 = std::chrono::steady_clock::now();
  const GarmentSkinningFit fit = fit_garment_skinning(to_matx3f(garment_.positions), to_matx3f(garment_.normals),
                                                      as_mat(garment_.weights), as_mat(garment_.diffused), bones, scans);
  std::string curve, names;
  for (const double d : fit.distance_mm) curve += fmt::format(" {:.2f}", d);
  for (const int b : fit.bones) names += fmt::format(" {}", b);
  log::info("garment skinning fitted on {} training scans in {:.1f} s: bones{}; mean distance of the LBS-posed garment "
            "points to the scans (mm, start then per round){}; {:.0f} % of point-frame pairs matched",
            scans.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), names, curve,
            100.0 * fit.matched);
  set_garment_weights(garment_, to_tensor(fit.weights));
}

// hand_skinning "auto": bare hands (the template scan's hand vertices, median, within
// bare_hand_distance of the posed body) take the body's skinning; gloves keep LBSNet's and their
// offsets (hand_offset_reg 1).
void Trainer::resolve_auto_hand_skinning(const VecXi& scan_regions, const MatX3f& body_vertices) {
  std::vector<int64_t> on;
  for (int64_t i = 0; i < scan_regions.size(); ++i)
    if (data::is_hand(scan_regions[i])) on.push_back(i);
  MatX3f hands(static_cast<int64_t>(on.size()), 3);
  for (size_t i = 0; i < on.size(); ++i) hands.row(static_cast<int64_t>(i)) = template_scan_.vertices.row(on[i]);
  const double d = avatar::median_distance_to_body(hands, body_vertices, to_matx3i(model_.faces()));
  const bool bare = !on.empty() && d <= o_.bare_hand_distance;
  o_.hand_skinning = bare ? "body" : "lbsnet";
  if (!bare) o_.hand_offset_reg = 1.0;
  log::info("hand_skinning auto: the template scan's {} hand vertices are {:.2f} mm (median) from the body's hands "
            "({} {:.2f} mm): '{}'{}",
            on.size(), d * 1e3, bare ? "<=" : ">", o_.bare_hand_distance * 1e3, o_.hand_skinning,
            bare ? "" : ", hand_offset_reg 1");
}

// eq. (12), first term: LBSNet at the body model's vertices in the template pose vs the model's
// own weights; squared error summed over bones, mean over vertices (hand vertices weighted
// hand_lbs_reg).
torch::Tensor Trainer::lbs_reg_loss() {
  auto w = lbs_->forward(smplx_template_.unsqueeze(0))[0];  // [V,J]
  auto e = (w - smplx_weights_).pow(2).sum(-1);            // [V]
  auto loss = lbs_vertex_w_.defined() ? (e * lbs_vertex_w_).mean() : e.mean();
  if (garment_.size() == 0) return loss;
  // The same at the garment points against the diffused weights, so LBSNet blends the thighs there.
  auto wg = lbs_->forward(garment_.positions.unsqueeze(0))[0];  // [G,J]
  return loss + o_.garment_lbs * (wg - garment_.weights).pow(2).sum(-1).mean();
}

// Template samples on the garment and their 6 nearest garment neighbours: once posed, each pair
// keeps its template distance, so the sheet neither tears nor gathers into strips (squared
// metres, like the Chamfer terms). x [N,3] template samples, posed [B,N,3].
torch::Tensor Trainer::garment_surface_loss(const geometry::SurfaceSamples& ts, const torch::Tensor& x,
                                            const torch::Tensor& posed) {
  std::vector<int64_t> on;
  for (int64_t i = 0; i < ts.size(); ++i)
    if (garment_.far_face[static_cast<size_t>(ts.face_ids[i])]) on.push_back(i);
  constexpr int k = 7;  // the point itself + 6 neighbours
  if (static_cast<int64_t>(on.size()) < k) return torch::zeros({});
  MatX3f xs(static_cast<int64_t>(on.size()), 3);
  for (size_t i = 0; i < on.size(); ++i) xs.row(static_cast<int64_t>(i)) = ts.points.row(on[i]);
  const geometry::KdTree tree(xs);
  std::vector<int64_t> a, b;
  int64_t nb[k];
  float d2[k];
  for (int64_t i = 0; i < xs.rows(); ++i) {
    const int found = tree.knn(xs.row(i).data(), k, nb, d2);
    for (int j = 0; j < found; ++j)
      if (nb[j] != i) a.push_back(on[static_cast<size_t>(i)]), b.push_back(on[static_cast<size_t>(nb[j])]);
  }
  const auto ia = torch::tensor(a, torch::kInt64), ib = torch::tensor(b, torch::kInt64);
  auto length = [](const torch::Tensor& e) { return (e.pow(2).sum(-1) + 1e-12).sqrt(); };
  const auto rest = length(x.index_select(0, ia) - x.index_select(0, ib));              // [E]
  const auto now = length(posed.index_select(1, ia) - posed.index_select(1, ib));       // [B,E]
  return (now - rest).pow(2).mean();
}

std::unique_ptr<torch::optim::Optimizer> Trainer::make_optimizer(int stage) {
  using torch::optim::Adam;
  using torch::optim::AdamOptions;
  switch (stage) {
    case kStage0: return std::make_unique<Adam>(lbs_->parameters(), AdamOptions(o_.stage0_lr));
    case kGeometry: {
      // Per-network learning rates (paper section 3.5).
      std::vector<torch::optim::OptimizerParamGroup> groups;
      groups.emplace_back(delta_->parameters(), std::make_unique<AdamOptions>(o_.lr_delta));
      groups.emplace_back(lbs_->parameters(), std::make_unique<AdamOptions>(o_.lr_lbs));
      return std::make_unique<Adam>(groups, AdamOptions(o_.lr_delta));
    }
    case kSemantic: return std::make_unique<Adam>(std::vector<torch::Tensor>{sem_points_}, AdamOptions(o_.semantic_lr));
    case kAutoencoder: {
      auto params = encoder_->parameters();
      for (auto& p : decoder_->parameters()) params.push_back(p);
      return std::make_unique<Adam>(params, AdamOptions(o_.ae_lr));
    }
    case kAppearance: return std::make_unique<Adam>(std::vector<torch::Tensor>{features_}, AdamOptions(o_.lr_features));
  }
  SPA_THROW("bad stage {}", stage);
}

LossRow Trainer::step_stage0(torch::optim::Optimizer& opt) {
  opt.zero_grad();
  auto loss = lbs_reg_loss();
  loss.backward();
  opt.step();
  return {{"total", loss.item<double>()}, {"lbs_reg", loss.item<double>()}};
}

avatar::CorrectiveField Trainer::frame_correctives(const std::vector<int>& frames) const {
  std::vector<torch::Tensor> offset, turn;
  for (int f : frames) {
    offset.push_back(frames_[f].correctives.offset);
    turn.push_back(frames_[f].correctives.turn);
  }
  return {torch::cat(offset), torch::cat(turn)};
}

torch::Tensor Trainer::scan_partner_mask(const std::vector<int>& frames, const torch::Tensor& posed) {
  const auto p = posed.detach().contiguous();
  auto mask = torch::ones({p.size(0), p.size(1)}, torch::kFloat32);
  for (size_t b = 0; b < frames.size(); ++b) {
    const auto beyond = frames_[frames[b]].holes->beyond_boundary(to_matx3f(p[static_cast<int64_t>(b)]),
                                                                  static_cast<float>(o_.scan_hole_distance));
    auto* m = mask[static_cast<int64_t>(b)].data_ptr<float>();
    for (size_t i = 0; i < beyond.size(); ++i)
      if (beyond[i]) m[i] = 0;
  }
  return mask;
}

LossRow Trainer::step_geometry(torch::optim::Optimizer& opt, int64_t step) {
  const auto& L = o_.loss;
  const bool ref = L.mode == "ref";
  const auto all = batch_frames(o_.seed, kGeometry, step, o_.batch, static_cast<int>(frames_.size()));
  const auto sh = shard(static_cast<int64_t>(all.size()));
  const std::vector<int> fr(all.begin() + sh.begin, all.begin() + sh.end);  // this rank's frames
  const int64_t B = static_cast<int64_t>(fr.size()), N = o_.points;
  // Template samples (template space) and target scan samples (pose space), N each (ref).
  const auto ts = geometry::sample_surface(template_scan_, N, seed_of(o_.seed, kGeometry, step, 1000), template_face_weights());
  const auto x = to_t(ts.points), n = to_t(ts.normals);  // [N,3]
  const auto scans = sample_scans(fr, N, seed_of(o_.seed, kGeometry, step), true, sh.begin);
  std::vector<torch::Tensor> conds, bones;
  for (int f : fr) {
    conds.push_back(frames_[f].cond);
    bones.push_back(frames_[f].bones);
  }
  const auto cond = torch::stack(conds), bone = torch::stack(bones);

  avatar::DeformOptions dopt;
  const bool stage1 = step < o_.stage1_steps;
  dopt.lbs_at_undeformed = stage1;
  dopt.detach_weights = stage1;
  if (template_vertex_weights_.defined())
    dopt.fixed = avatar::interpolate_skinning(template_vertex_weights_, template_scan_.faces, template_hand_face_,
                                              ts.face_ids, ts.barycentrics);
  if (!scan_anchors_.empty())
    dopt.correctives = avatar::point_correctives(
        frame_correctives(fr), avatar::anchors_of_samples(scan_anchors_, template_scan_.faces, ts.face_ids, ts.barycentrics));
  opt.zero_grad();
  auto d = avatar::deform_points(delta_, lbs_, x, n, cond, bone, dopt);

  const auto region_w = torch::from_blob(region_w_.data(), {5}, torch::kFloat32).index({scans.regions});  // [B,N]
  const auto region_n = torch::from_blob(region_n_.data(), {5}, torch::kFloat32).index({scans.regions});
  LossRow row;
  // How far the body's correctives move the points this step (mean, mm): train_log.csv.
  if (dopt.correctives.offset.defined()) row["correctives_mm"] = dopt.correctives.offset.norm(2, -1).mean().item<double>() * 1e3;
  auto total = torch::zeros({}, torch::kFloat32);
  torch::Tensor partner;  // [B,N] 0 for avatar points beyond their scan's holes (scan_holes), else 1
  if (o_.scan_holes) {
    partner = scan_partner_mask(fr, d.points);
    row["beyond_holes"] = 1.0 - partner.mean().item<double>();
  }
  if (L.chamfer) {
    losses::ChamferOptions co;
    if (ref) co.weights2 = region_w;  // each p1 -> p2 term takes its nearest scan point's region weight
    co.mask1 = partner;
    auto c = losses::chamfer_distance(d.points, scans.points, co).loss.mean();
    row["chamfer"] = c.item<double>();
    total = total + (ref ? c : c * L.w_chamfer);
  }
  if (L.emd || L.normal) {
    torch::Tensor phi;  // [B,N]
    {
      torch::NoGradGuard ng;
      phi = geometry::emd_assignment(d.points.detach(), scans.points, emd_opts_);
    }
    // Squared length of each pair [B,N]; how far the bijection stretches them (train_log.csv:
    // emd_p99_mm, the 99th percentile), and the pairs beyond emd_max_distance, left out of both
    // terms (emd_far: their fraction).
    const auto pair2 = (d.points - geometry::gather_points(scans.points, phi)).pow(2).sum(-1);
    const auto gap2 = pair2.detach();
    row["emd_p99_mm"] = 1e3 * std::sqrt(torch::quantile(gap2.flatten(), 0.99).item<double>());
    torch::Tensor near;  // [B,N] 1 for the pairs kept
    if (L.emd_max_distance > 0) {
      near = (gap2 <= L.emd_max_distance * L.emd_max_distance).to(torch::kFloat32);
      row["emd_far"] = 1.0 - near.mean().item<double>();
    }
    if (L.emd) {
      auto d2 = pair2;
      if (!L.emd_squared) d2 = (d2 + 1e-12).sqrt();
      auto w = ref ? region_w.gather(1, phi) : torch::full_like(d2, L.w_emd);
      if (partner.defined()) w = w * partner;
      if (near.defined()) w = w * near;
      auto e = (w * d2).mean();
      row["emd"] = (d2.mean()).item<double>();
      total = total + e;
    }
    if (L.normal) {
      const auto np = geometry::gather_points(scans.normals, phi);
      const auto cosv = torch::nn::functional::cosine_similarity(
          d.normals, np, torch::nn::functional::CosineSimilarityFuncOptions().dim(-1).eps(1e-8));
      auto w = region_n.gather(1, phi);
      if (partner.defined()) w = w * partner;
      if (near.defined()) w = w * near;
      auto nl = (w * (1 - cosv)).mean();
      row["normal"] = (1 - cosv).mean().item<double>();
      total = total + nl;
    }
  }
  if (L.lbs_reg) {
    auto r = lbs_reg_loss();
    row["lbs_reg"] = r.item<double>();
    total = total + r * (ref ? L.ref_lbs_reg : L.w_reg);
  }
  if (L.offset_reg) {
    auto o2 = d.offset.pow(2).sum(-1);  // [B,N]
    if (!template_offset_w_.empty()) {
      std::vector<float> w(static_cast<size_t>(N));
      for (int64_t i = 0; i < N; ++i) w[static_cast<size_t>(i)] = template_offset_w_[static_cast<size_t>(ts.face_ids[i])];
      o2 = o2 * torch::tensor(w).unsqueeze(0);
    }
    auto r = o2.mean();
    row["offset_reg"] = r.item<double>();
    total = total + r * (ref ? L.ref_offset_reg : L.w_reg);
  }
  if (garment_.size() > 0 && o_.garment_surface > 0) {
    auto r = garment_surface_loss(ts, x, d.points);
    row["garment_surface"] = r.item<double>();
    total = total + o_.garment_surface * r;
  }
  SPA_CHECK(torch::isfinite(total).item<bool>(), "geometry step {}: the loss is not finite ({}); lower the "
            "learning rates or check the scans", step, total.item<double>());
  row["total"] = total.item<double>();
  const bool learn = total.requires_grad();
  if (learn) total.backward();
  sync_step(opt, learn, B, static_cast<int64_t>(all.size()), row, kGeometry, step);
  if (learn) opt.step();
  return row;
}

LossRow Trainer::step_semantic(torch::optim::Optimizer& opt, int64_t step) {
  const int64_t N = sem_points_.size(0);
  const auto ts = geometry::sample_surface(template_scan_, N, seed_of(o_.seed, kSemantic, step), template_face_weights());
  const auto y = to_t(ts.points).unsqueeze(0);
  opt.zero_grad();
  const auto p = sem_points_.unsqueeze(0);
  auto c = losses::chamfer_distance(p, y).mean();
  torch::Tensor phi;
  {
    torch::NoGradGuard ng;
    phi = geometry::emd_assignment(p.detach(), y, semantic_emd_opts_);
  }
  auto e = (p - geometry::gather_points(y, phi)).pow(2).sum(-1).mean();
  auto m = torch::mse_loss(sem_points_, semantic_.positions);
  auto total = o_.semantic_chamfer * c + o_.semantic_emd * e + o_.semantic_start * m;
  total.backward();
  // Garment points were seeded on the template scan and stay where they are: pulled by both walls
  // of a thin garment they would settle midway (1.5 mm into a 3 mm skirt, measured), where the
  // mesher cancels the two walls. They still take their share of the scan in the matching.
  if (const int64_t G = garment_.size(); G > 0) sem_points_.mutable_grad().narrow(0, N - G, G).zero_();
  opt.step();
  return {{"total", total.item<double>()}, {"chamfer", c.item<double>()}, {"emd", e.item<double>()},
          {"start_mse", m.item<double>()}};
}

LossRow Trainer::step_autoencoder(torch::optim::Optimizer& opt, int64_t step) {
  const int64_t P = color_pool_.size(0);
  auto gen = at::detail::createCPUGenerator(seed_of(o_.seed, kAutoencoder, step));
  const auto all = torch::randint(P, {std::min<int64_t>(o_.ae_batch, P)}, gen, torch::kInt64);
  const auto sh = shard(all.size(0));
  const auto idx = all.slice(0, sh.begin, sh.end);  // this rank's colours
  const auto c = color_pool_.index_select(0, idx);
  opt.zero_grad();
  const auto z = encoder_->forward(c);
  const auto r = decoder_->forward(z);
  // (ref) L1 reconstruction plus a small latent L2, so features stay in a compact range.
  auto l1 = (r - c).abs().mean();
  auto lz = z.pow(2).mean();
  auto total = l1 + o_.ae_latent_l2 * lz;
  total.backward();
  LossRow row{{"total", total.item<double>()}, {"color_l1", l1.item<double>()}};
  sync_step(opt, true, sh.size(), all.size(0), row, kAutoencoder, step);
  opt.step();
  return row;
}

LossRow Trainer::step_appearance(torch::optim::Optimizer& opt, int64_t step) {
  const auto all = batch_frames(o_.seed, kAppearance, step, o_.batch, static_cast<int>(frames_.size()));
  const auto sh = shard(static_cast<int64_t>(all.size()));
  const std::vector<int> fr(all.begin() + sh.begin, all.begin() + sh.end);  // this rank's frames
  const auto scans = sample_scans(fr, o_.appearance_points, seed_of(o_.seed, kAppearance, step), false, sh.begin);
  std::vector<torch::Tensor> posed;
  for (int f : fr) posed.push_back(posed_cache_[f]);
  const auto ref = torch::stack(posed);  // [B,N,3]
  const auto knn = geometry::knn_points(scans.points, ref, o_.knn);  // idx [B,M,K]
  // eq. (14) as inverse distance weighting (the printed d_i^j is the IDW weight 1/d; guard d = 0).
  auto w = 1.0 / knn.sqdist.sqrt().clamp_min(1e-6);
  w = w / w.sum(-1, true);  // [B,M,K]
  opt.zero_grad();
  const int64_t B = ref.size(0), M = scans.points.size(1), K = o_.knn, C = features_.size(1);
  const auto f = features_.index_select(0, knn.idx.reshape({-1})).view({B, M, K, C});
  const auto agg = (w.unsqueeze(-1) * f).sum(2);  // [B,M,C]
  const auto c = decoder_->forward(agg);
  auto mse = torch::mse_loss(c, scans.colors);  // eq. (15)
  auto total = o_.w_color * mse;
  total.backward();
  LossRow row{{"total", total.item<double>()}, {"color_mse", mse.item<double>()}};
  sync_step(opt, true, sh.size(), static_cast<int64_t>(all.size()), row, kAppearance, step);
  opt.step();
  return row;
}

void Trainer::begin_stage(int stage) {
  torch::NoGradGuard ng;
  if (stage == kSemantic && !sem_points_.defined()) {
    // Fixed (face, barycentric) samples on the body model (section 6), placed in the template pose.
    avatar::SemanticSampleOptions so;
    so.n = o_.semantic_points;
    so.seed = o_.semantic_seed;
    if (o_.hand_density != 1.0) {
      const torch::Tensor bf = model_.faces().to(torch::kCPU, torch::kInt).contiguous();
      const MatX3i faces = Eigen::Map<const MatX3i>(bf.data_ptr<int32_t>(), bf.size(0), 3);
      const VecXi vr = Eigen::Map<const VecXi>(vertex_regions_.data(), static_cast<Eigen::Index>(vertex_regions_.size()));
      so.face_weights = data::region_face_weights(faces, vr, region_density_);
    }
    if (garment_.size() > 0 && o_.garment_hide_distance > 0) {
      const MatX3i faces = to_matx3i(model_.faces());
      const MatX3f body = to_matx3f(smplx_template_);
      const std::vector<uint8_t> hidden =
          hidden_body_faces(template_scan_, body, faces, o_.garment_hide_distance, o_.garment_min_area);
      if (so.face_weights.empty()) so.face_weights.assign(hidden.size(), 1.0f);
      const VecXf areas = face_areas(body, faces);
      double hidden_area = 0, area = 0;
      for (size_t f = 0; f < hidden.size(); ++f) {
        area += areas[static_cast<int64_t>(f)];
        if (hidden[f]) {
          so.face_weights[f] = 0;
          hidden_area += areas[static_cast<int64_t>(f)];
        }
      }
      SPA_CHECK(hidden_area < 0.9 * area,
                "garment points: {:.1f} % of the body's surface is farther than garment_hide_distance = {} m from the "
                "template scan; is the scan aligned with its SMPL-X fit? (0 turns the hiding off)",
                100.0 * hidden_area / std::max(area, 1e-12), o_.garment_hide_distance);
      log::info("garment points: {:.1f} % of the body's surface lies farther than {} m from the template scan "
                "(under the garment) and gets no body points", 100.0 * hidden_area / std::max(area, 1e-12),
                o_.garment_hide_distance);
    }
    semantic_ = avatar::semantic_samples(model_, smplx_template_, so);
    if (garment_.size() > 0) {
      // Garment points follow the body samples; face id -1: not on the body model.
      const int64_t G = garment_.size();
      semantic_.face_ids = torch::cat({semantic_.face_ids, torch::full({G}, -1, torch::kInt64)});
      semantic_.barycentrics = torch::cat({semantic_.barycentrics, torch::zeros({G, 3})});
      semantic_.labels = torch::cat({semantic_.labels, garment_.labels});
      semantic_.positions = torch::cat({semantic_.positions, garment_.positions});
    }
    sem_points_ = semantic_.positions.clone().set_requires_grad(true);
    if (o_.hand_skinning == "body")
      semantic_skinning_ = avatar::hand_skinning_of_points(model_, semantic_.face_ids, semantic_.barycentrics);
  }
  if (stage == kAutoencoder && !color_pool_.defined()) {
    std::vector<torch::Tensor> pool;
    const int64_t per = std::max<int64_t>(1, o_.attribute_samples / static_cast<int64_t>(frames_.size()));
    for (size_t i = 0; i < frames_.size(); ++i) {
      auto s = geometry::sample_surface(frames_[i].scan, per, seed_of(o_.seed, kAutoencoder, -1, i));
      if (s.colors.rows() == per) pool.push_back(to_t(s.colors));
    }
    color_pool_ = pool.empty() ? torch::full({1, 3}, 0.5f) : torch::cat(pool);
  }
  if (stage == kAppearance) {
    // The decoder is frozen (paper section 3.4): only the features learn.
    for (auto& p : decoder_->parameters()) p.set_requires_grad(false);
    if (!features_.defined()) {
      features_ = encoder_->forward(sem_colors_).detach().clone().set_requires_grad(true);
    }
    // The networks are frozen from here on: pose the semantic points to every frame once.
    std::vector<torch::Tensor> posed;
    avatar::DeformOptions dopt;
    dopt.fixed = semantic_skinning_;
    avatar::BodyAnchors anchors;
    if (o_.body_correctives)
      anchors = avatar::point_body_anchors(sem_points_, semantic_.face_ids, semantic_.barycentrics,
                                           to_matx3i(model_.faces()), to_matx3f(smplx_template_));
    for (const auto& f : frames_) {
      if (!anchors.empty()) dopt.correctives = avatar::point_correctives(f.correctives, anchors);
      auto d = avatar::deform_points(delta_, lbs_, sem_points_.detach(), sem_normals_, f.cond.unsqueeze(0),
                                     f.bones.unsqueeze(0), dopt);
      posed.push_back(d.points[0]);
    }
    posed_cache_ = torch::stack(posed);
  }
}

void Trainer::end_stage(int stage) {
  torch::NoGradGuard ng;
  if (stage == kAutoencoder && lead()) {
    // Kept next to the avatar so that later subjects can reuse it (config key color_autoencoder).
    io::NpzMap arrays;
    for (auto& [k, v] : nn::module_state(*encoder_)) arrays["encoder/" + k] = io::tensor_to_npy(v);
    for (auto& [k, v] : nn::module_state(*decoder_)) arrays["decoder/" + k] = io::tensor_to_npy(v);
    io::write_npz(req_.out / "color_autoencoder.npz", arrays);
  }
  if (stage == kSemantic) {
    // Normal and colour of each semantic point from the closest template-scan face, found through
    // dense seeded samples of the scan (each sample carries its face's normal and colour).
    const auto dense = geometry::sample_surface(template_scan_, o_.attribute_samples, seed_of(o_.seed, kSemantic, -1));
    geometry::KdTree tree(dense.points);
    const auto pts = to_matx3f(sem_points_.detach());
    MatX3f nrm(pts.rows(), 3), col(pts.rows(), 3);
    const bool has_c = dense.colors.rows() == dense.points.rows();
    for (int64_t i = 0; i < pts.rows(); ++i) {
      const int64_t j = tree.nearest(pts.row(i).data());
      nrm.row(i) = dense.normals.row(j);
      col.row(i) = has_c ? Eigen::RowVector3f(dense.colors.row(j)) : Eigen::RowVector3f(0.5f, 0.5f, 0.5f);
    }
    sem_normals_ = to_t(nrm);
    // A garment point's normal is its own face's: the nearest sample may lie on the other wall.
    if (const int64_t G = garment_.size(); G > 0) sem_normals_.narrow(0, pts.rows() - G, G).copy_(garment_.normals);
    sem_colors_ = to_t(col);
  }
}

void Trainer::sync_step(torch::optim::Optimizer& opt, bool learn, int64_t local, int64_t global, LossRow& row,
                        int stage, int64_t step) {
  if (group_->size() == 1) return;
  std::vector<torch::Tensor> params;
  if (learn)
    for (auto& g : opt.param_groups())
      for (const auto& p : g.params()) params.push_back(p);
  dist::allreduce_gradients(*group_, params, static_cast<double>(local) / static_cast<double>(global), &row,
                            fmt::format("{} step {}", stage_name(stage), step));
}

void Trainer::broadcast_state(const std::string& what) {
  if (group_->size() == 1) return;
  // Every float tensor a later step reads: the ranks then agree bit for bit, whatever thread
  // counts or libraries they run with. Integer tensors (semantic face ids, labels) come from the
  // same seeds or the same checkpoint on every rank.
  std::vector<torch::Tensor> ts;
  for (const auto& [name, m] : modules()) {
    for (const auto& p : m->parameters()) ts.push_back(p);
    for (const auto& b : m->buffers())
      if (b.scalar_type() == torch::kFloat32) ts.push_back(b);
  }
  for (const auto* t : {&sem_points_, &sem_normals_, &sem_colors_, &semantic_.positions, &features_})
    if (t->defined()) ts.push_back(*t);
  dist::broadcast_tensors(*group_, ts, what);
}

CheckpointState Trainer::snapshot(int stage, int64_t step, torch::optim::Optimizer* opt) {
  CheckpointState s;
  s.stage = stage;
  s.step = step;
  s.options = o_.to_json();
  s.log_csv = log_.to_csv();
  s.seconds = seconds_before_;
  s.modules = modules();
  auto put = [&](const char* k, const torch::Tensor& t) {
    if (t.defined()) s.tensors[k] = t.detach();
  };
  put("sem_points", sem_points_);
  put("sem_normals", sem_normals_);
  put("sem_colors", sem_colors_);
  put("sem_start", semantic_.positions);
  put("sem_face_ids", semantic_.face_ids);
  put("sem_bary", semantic_.barycentrics);
  put("sem_labels", semantic_.labels);
  put("features", features_);
  s.optimizer = opt;
  return s;
}

void Trainer::restore(const CheckpointState& s) {
  auto get = [&](const char* k) {
    auto it = s.tensors.find(k);
    return it == s.tensors.end() ? torch::Tensor() : it->second.clone();
  };
  if (auto t = get("sem_points"); t.defined()) sem_points_ = t.set_requires_grad(true);
  sem_normals_ = get("sem_normals");
  sem_colors_ = get("sem_colors");
  semantic_.positions = get("sem_start");
  semantic_.face_ids = get("sem_face_ids");
  semantic_.barycentrics = get("sem_bary");
  semantic_.labels = get("sem_labels");
  if (auto t = get("features"); t.defined()) features_ = t.set_requires_grad(true);
  log_ = LossLog::from_csv(s.log_csv);
  seconds_before_ = s.seconds;
}

Avatar Trainer::make_avatar() const {
  Avatar a;
  a.points = sem_points_.detach().clone();
  a.normals = sem_normals_.clone();
  a.labels = semantic_.labels.clone();
  a.features = features_.detach().clone();
  a.face_ids = semantic_.face_ids.clone();
  a.barycentrics = semantic_.barycentrics.clone();
  a.A_template = A_template_.clone();
  a.mean_betas = mean_betas_.clone();
  a.template_expression = template_expr_.clone();
  a.template_body_pose = template_params_body_pose_.clone();
  a.delta_net_options = delta_opts_;
  a.lbs_net_options = lbs_opts_;
  a.color_options = color_opts_;
  a.lbs_parents = model_.parents();
  a.delta_net = delta_;
  a.lbs_net = lbs_;
  a.color_decoder = decoder_;
  a.delta_net->eval();
  a.lbs_net->eval();
  a.color_decoder->eval();
  a.body = avatar::BodyFingerprint::of(model_);
  a.config = o_.to_json();
  a.config["subject"] = req_.subject.string();
  // Absolute: later verbs (animate, eval, bench) run from other folders.
  a.config["model"] = fs::absolute(req_.model_path).lexically_normal().string();
  a.provenance = avatar::Provenance::current();
  a.provenance.subject = req_.subject.string();
  a.provenance.seed = o_.seed;
  return a;
}

TrainResult Trainer::run() {
  // Only rank 0 touches the output folder; in a group the others may run on machines without it.
  const fs::path ckpt = req_.out / "checkpoint.pt";
  bool replace = false;
  if (lead()) {
    SPA_CHECK(!(req_.resume && req_.force), "spa train: --resume continues '{}' and --force replaces it; pass one",
              req_.out.string());
    if (req_.resume) {
      // --resume continues an earlier run of spa train in `out`, and nothing else.
      std::error_code ec;
      const bool used = fs::is_directory(req_.out, ec) && !fs::is_empty(req_.out, ec);
      SPA_CHECK(!used || holds_own_output(req_.out, train_output_files()),
                "spa train --resume: output folder '{}' is not empty and holds no earlier spa train run (no avatar.json, "
                "train_config.json or checkpoint.pt); choose a new or empty --out (--force replaces only such a run too)",
                req_.out.string());
      SPA_CHECK(fs::exists(ckpt) || !fs::exists(req_.out / "avatar.json"),
                "spa train --resume: '{}' holds a finished avatar and no checkpoint, nothing to resume; pass --force "
                "(not --resume) to train it again",
                req_.out.string());
    } else {
      SPA_CHECK(req_.force || !fs::exists(ckpt),
                "'{}' holds a checkpoint of an unfinished run: pass --resume to continue it, --force to start again, "
                "or choose another --out",
                ckpt.string());
      replace = require_new_or_empty_output_dir(req_.out, req_.force, "spa train", train_output_files());
    }
    if (!replace) ensure_writable_dir(req_.out);
  }
  prepare();
  if (replace) {  // --force: the inputs are read; the earlier avatar goes now
    remove_output_dir(req_.out, "spa train", train_output_files());
    ensure_writable_dir(req_.out);
  }
  const int world = group_->size();
  SPA_CHECK(world <= o_.batch && world <= o_.ae_batch, "WORLD_SIZE={} is larger than the batch ({} frames per step, "
            "ae_batch {}): every rank needs a share of each step; run at most {} ranks or raise batch", world, o_.batch,
            o_.ae_batch, std::min(o_.batch, o_.ae_batch));
  build_networks();
  if (lead()) write_json_file(req_.out / "train_config.json", o_.to_json());

  // --resume in a group: rank 0's checkpoint, sent to every rank (no shared file system needed),
  // so that any world size continues any checkpoint: its state holds no per-rank part.
  fs::path resume_from = ckpt;
  bool have_ckpt = req_.resume && lead() && fs::exists(ckpt);
  struct RemoveOnExit {
    fs::path path;
    ~RemoveOnExit() {
      std::error_code ec;
      if (!path.empty()) fs::remove(path, ec);
    }
  } received;
  if (world > 1 && req_.resume) {
    std::string bytes;
    if (have_ckpt) {
      const auto b = read_file_bytes(ckpt);
      bytes.assign(b.begin(), b.end());
    }
    group_->broadcast_bytes(bytes, 0, "sending rank 0's checkpoint");
    have_ckpt = !bytes.empty();
    if (have_ckpt && !lead()) {
      resume_from = received.path =
          fs::temp_directory_path() / fmt::format("spa-resume-{}-rank{}.pt", getpid(), group_->rank());
      write_text_atomic(resume_from, bytes);
    }
  }

  int start_stage = 0;
  int64_t start_step = 0;
  std::optional<CheckpointState> resumed;
  if (have_ckpt) {
    resumed = read_checkpoint(resume_from, modules());
    // Only run-control keys may differ between the interrupted run and its continuation.
    Json a = resumed->options, b = o_.to_json();
    for (const char* k : {"stop_after", "checkpoint_every"}) {
      a.erase(k);
      b.erase(k);
    }
    SPA_CHECK(a == b, "'{}' was written with a different training config; resume with the same preset and "
              "config (see {}/train_config.json), or start a new --out", ckpt.string(), req_.out.string());
    restore(*resumed);
    start_stage = resumed->stage;
    start_step = resumed->step;
    log::info("resuming from {}: stage {} step {}", ckpt.string(), stage_name(start_stage), start_step);
  } else if (req_.resume) {
    log::info("no checkpoint in {}: starting from the beginning", req_.out.string());
  }
  broadcast_state("rank 0's initial parameters");

  TrainResult result;
  std::array<int64_t, kNumStages> totals{};
  for (int s = 0; s < kNumStages; ++s) {
    totals[s] = stage_steps(s);
    result.steps_total += totals[s];
  }
  int64_t global = 0;
  for (int s = 0; s < start_stage; ++s) global += totals[s];
  global += start_step;
  bool stop_requested = false;  // by on_step: honoured before the next step, like stop_after
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return seconds_before_ + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };

  for (int stage = start_stage; stage < kNumStages; ++stage) {
    begin_stage(stage);
    const int64_t total = totals[stage];
    int64_t step = stage == start_stage ? start_step : 0;
    auto opt = make_optimizer(stage);
    if (resumed && stage == start_stage && resumed->has_optimizer) load_optimizer(resume_from, *opt);
    Progress prog(stage_name(stage), total);
    prog.start_at(step);
    const auto traffic0 = group_->allreduce_traffic();
    auto save = [&](int st, int64_t sp, torch::optim::Optimizer* op) {
      if (!lead()) return;
      const double before = seconds_before_;
      seconds_before_ = elapsed();
      write_checkpoint(ckpt, snapshot(st, sp, op));
      log_.write_csv(req_.out / "train_log.csv");
      seconds_before_ = before;
    };
    for (; step < total; ++step) {
      if ((o_.stop_after >= 0 && global >= o_.stop_after) || stop_requested) {
        save(stage, step, opt.get());
        result.steps_done = global;
        result.seconds = elapsed();
        log::info("stopped after {} steps ({}); continue with --resume", global,
                  stop_requested ? "on request" : "stop_after");
        return result;
      }
      LossRow row;
      switch (stage) {
        case kStage0: row = step_stage0(*opt); break;
        case kGeometry: row = step_geometry(*opt, step); break;
        case kSemantic: row = step_semantic(*opt, step); break;
        case kAutoencoder: row = step_autoencoder(*opt, step); break;
        case kAppearance: row = step_appearance(*opt, step); break;
      }
      log_.add(stage_name(stage), step, elapsed(), row);
      ++global;
      prog.tick(1, format_row(row));
      if (req_.on_step && !req_.on_step({stage_name(stage), step + 1, total, global, result.steps_total, &row}))
        stop_requested = true;
      if (o_.checkpoint_every > 0 && (step + 1) % o_.checkpoint_every == 0 && step + 1 < total)
        save(stage, step + 1, opt.get());
    }
    prog.finish();
    if (group_->size() > 1 && step > 0) {  // one line per stage: what the data parallelism cost
      const auto& t = group_->allreduce_traffic();
      const int64_t calls = t.calls - traffic0.calls;
      log::info("{}: {} all-reduces, {:.3f} s ({:.2f} ms and {:.3f} MB per all-reduce) on {} ranks", stage_name(stage),
                calls, t.seconds - traffic0.seconds, 1e3 * (t.seconds - traffic0.seconds) / std::max<int64_t>(calls, 1),
                1e-6 * static_cast<double>(t.bytes - traffic0.bytes) / std::max<int64_t>(calls, 1), group_->size());
    }
    broadcast_state(fmt::format("rank 0's parameters after {}", stage_name(stage)));
    end_stage(stage);
    if (stage + 1 < kNumStages) save(stage + 1, 0, nullptr);
  }

  result.completed = true;
  result.steps_done = global;
  result.seconds = elapsed();
  result.avatar = make_avatar();
  result.avatar.provenance.train_seconds = result.seconds;
  if (!lead()) return result;
  result.avatar.save(req_.out);
  log_.write_csv(req_.out / "train_log.csv");
  write_loss_plot(log_, req_.out / "loss_curve.png");
  std::error_code ec;
  fs::remove(ckpt, ec);
  return result;
}

}  // namespace

const std::vector<std::string>& train_output_files() {
  static const std::vector<std::string> files = {"avatar.json", "train_config.json", "checkpoint.pt"};
  return files;
}

TrainResult train_avatar(const body::SmplxModel& model, const TrainRequest& request, const TrainOptions& options) {
  Trainer t(model, request, options);
  return t.run();
}

}  // namespace spa::train
