// Training configuration (presets, JSON round trip, unknown keys), the loss log and checkpoints.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "spa/core/error.h"
#include "spa/train/checkpoint.h"
#include "spa/train/loss_log.h"
#include "spa/train/train_options.h"
#include "test_util.h"

namespace spa::train {
namespace {

TrainOptions tiny() { return TrainOptions::preset_options("tiny"); }

TEST(TrainOptions, PresetsResolveAndUnknownKeysAreErrors) {
  for (const auto& p : TrainOptions::preset_names()) EXPECT_EQ(TrainOptions::preset_options(p).preset, p);
  EXPECT_THROW(TrainOptions::preset_options("huge"), Error);
  // The cpu preset trains with our auction; the paper preset keeps the authors' (MSN's).
  EXPECT_EQ(TrainOptions::preset_options("cpu").emd.at("method"), "auction");
  EXPECT_EQ(TrainOptions::preset_options("paper").emd.at("method"), "msn");
  EXPECT_EQ(TrainOptions::preset_options("demo").emd.at("method"), "msn");
  // Part-aware point budget: demo and cpu sample hands 4x denser; paper keeps uniform sampling.
  // cpu adds the rest of the bare-hand recipe (issue #16); paper keeps the authors' terms.
  EXPECT_EQ(TrainOptions::preset_options("demo").hand_density, 4.0);
  const auto cpu = TrainOptions::preset_options("cpu");
  EXPECT_EQ(cpu.hand_density, 4.0);
  EXPECT_EQ(cpu.points, 9258);
  EXPECT_EQ(cpu.semantic_points, 18516);
  EXPECT_EQ(cpu.hand_skinning, "auto");
  EXPECT_EQ(cpu.hand_offset_reg, 100.0);
  EXPECT_EQ(cpu.loss.ref_offset_reg, 10000.0);
  EXPECT_TRUE(cpu.body_correctives);
  EXPECT_EQ(cpu.loss.emd_max_distance, 0.05);
  EXPECT_EQ(TrainOptions::preset_options("demo").loss.emd_max_distance, 0.0);
  const auto paper = TrainOptions::preset_options("paper");
  EXPECT_EQ(paper.hand_density, 1.0);
  EXPECT_EQ(paper.hand_skinning, "lbsnet");
  EXPECT_EQ(paper.hand_offset_reg, 1.0);
  EXPECT_EQ(paper.loss.ref_offset_reg, 10.0);
  EXPECT_FALSE(paper.body_correctives);  // the authors leave the correctives to DeltaNet
  EXPECT_THROW(TrainOptions::resolve("tiny", Json{{"hand_density", "dense"}}, "test"), Error);
  EXPECT_THROW(TrainOptions::resolve("tiny", Json{{"garment_density", -1}}, "test"), Error);
  EXPECT_THROW(TrainOptions::resolve("tiny", Json{{"garment_skinning", "geodesic"}}, "test"), Error);
  EXPECT_EQ(TrainOptions::preset_options("tiny").garment_skinning, "fitted");
  EXPECT_EQ(TrainOptions::preset_options("cpu").garment_coupling, 0.0);  // the harmonic weights alone
  EXPECT_EQ(TrainOptions::resolve("tiny", Json{{"garment_coupling", 0.5}}, "test").garment_coupling, 0.5);
  EXPECT_EQ(TrainOptions::resolve("tiny", Json{{"garment_coupling", -1}}, "test").garment_coupling, -1.0);  // fit
  EXPECT_THROW(TrainOptions::resolve("tiny", Json{{"garment_coupling", 1.5}}, "test"), Error);
  EXPECT_THROW(TrainOptions::resolve("tiny", Json{{"garment_coupling", -0.5}}, "test"), Error);
  EXPECT_EQ(TrainOptions::resolve("tiny", Json{{"garment_skinning", "diffused"}}, "test").garment_skinning, "diffused");
  EXPECT_EQ(TrainOptions::resolve("tiny", Json{{"garment_skinning", "harmonic"}}, "test").garment_skinning, "harmonic");
  EXPECT_EQ(TrainOptions::preset_options("paper").loss.emd_max_distance, 0.0);  // every EMD pair, as the authors
  EXPECT_EQ(TrainOptions::resolve("tiny", Json{{"loss", {{"emd_max_distance", 0.05}}}}, "test").loss.emd_max_distance, 0.05);
  try {
    TrainOptions::resolve("tiny", Json{{"loss", {{"emd_max_distance", -0.05}}}}, "test");
    ADD_FAILURE() << "a negative emd_max_distance was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("loss.emd_max_distance is -0.05"), std::string::npos) << e.what();
  }
  // Garment points in cpu and demo (none appear on a tight subject); paper and tiny without.
  EXPECT_EQ(TrainOptions::preset_options("cpu").garment_density, 1.0);
  EXPECT_EQ(TrainOptions::preset_options("demo").garment_density, 1.0);
  EXPECT_EQ(TrainOptions::preset_options("paper").garment_density, 0.0);  // the paper's avatar
  EXPECT_EQ(TrainOptions::preset_options("tiny").garment_density, 0.0);
  // A config patches the preset's solver settings rather than replacing them.
  const auto msn = TrainOptions::resolve("cpu", Json{{"emd", {{"method", "msn"}}}}, "test");
  EXPECT_EQ(msn.emd.at("method"), "msn");
  EXPECT_DOUBLE_EQ(msn.emd.at("eps_final").get<double>(), 0.03);
  auto o = TrainOptions::resolve("tiny", Json{{"points", 256}, {"loss", {{"emd", false}}}}, "test");
  EXPECT_EQ(o.points, 256);
  EXPECT_FALSE(o.loss.emd);
  EXPECT_EQ(o.geometry_steps, tiny().geometry_steps);
  EXPECT_THROW(TrainOptions::resolve("tiny", Json{{"pionts", 256}}, "test"), Error);
  EXPECT_THROW(TrainOptions::resolve("tiny", Json{{"loss", {{"chamfr", 1}}}}, "test"), Error);
  // to_json -> apply_json is the identity (network patches merge into the preset's).
  auto p = TrainOptions::preset_options("paper");
  p.points = 1234;
  p.loss.region_normal[2] = 7;
  p.delta_net = Json{{"width", 100}};
  TrainOptions q = TrainOptions::preset_options("paper");
  q.apply_json(p.to_json(), "roundtrip");
  EXPECT_EQ(q.to_json(), p.to_json());
}

TEST(LossLog, CsvRoundTrips) {
  LossLog log;
  log.add("stage0", 0, 0.5, {{"total", 1.5}, {"lbs_reg", 1.5}});
  log.add("geometry", 3, 1.25, {{"total", 2.0}, {"chamfer", 1e-5}});
  const auto back = LossLog::from_csv(log.to_csv());
  ASSERT_EQ(back.entries().size(), 2u);
  EXPECT_EQ(back.entries()[1].stage, "geometry");
  EXPECT_DOUBLE_EQ(back.entries()[1].terms.at("chamfer"), 1e-5);
  EXPECT_EQ(back.entries()[1].terms.count("lbs_reg"), 0u);
}

TEST(Checkpoint, RoundTripsNetworksTensorsAndAdamState) {
  spa::test::TempDir dir("ckpt");
  torch::manual_seed(0);
  torch::nn::Linear net(4, 3);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-2));
  auto step = [&](torch::nn::Linear& n, torch::optim::Adam& o) {
    o.zero_grad();
    auto loss = n->forward(torch::ones({2, 4})).pow(2).sum();
    loss.backward();
    o.step();
  };
  step(net, opt);
  CheckpointState s;
  s.stage = 2;
  s.step = 17;
  s.options = tiny().to_json();
  s.log_csv = "stage,step,seconds\n";
  s.seconds = 3.5;
  s.modules = {{"net", net.get()}};
  s.tensors = {{"features", torch::arange(6.0).view({2, 3})}};
  s.optimizer = &opt;
  write_checkpoint(dir / "c.pt", s);
  // A second network continues from the checkpoint and takes the same next step.
  torch::manual_seed(5);
  torch::nn::Linear net2(4, 3);
  auto r = read_checkpoint(dir / "c.pt", {{"net", net2.get()}});
  EXPECT_EQ(r.stage, 2);
  EXPECT_EQ(r.step, 17);
  EXPECT_DOUBLE_EQ(r.seconds, 3.5);
  EXPECT_TRUE(r.has_optimizer);
  EXPECT_EQ(r.options, tiny().to_json());
  EXPECT_TRUE(torch::equal(r.tensors.at("features"), torch::arange(6.0).view({2, 3})));
  torch::optim::Adam opt2(net2->parameters(), torch::optim::AdamOptions(1e-2));
  load_optimizer(dir / "c.pt", opt2);
  step(net, opt);
  step(net2, opt2);
  EXPECT_TRUE(torch::allclose(net->weight, net2->weight, 1e-6, 1e-7));
  EXPECT_THROW(read_checkpoint(dir / "missing.pt", {}), Error);
}

}  // namespace
}  // namespace spa::train
