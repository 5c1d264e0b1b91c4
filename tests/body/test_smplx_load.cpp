// Model validation: every malformed array gives an error naming the file, key and shapes.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "body_test_model.h"
#include "spa/body/smplx_model.h"
#include "spa/core/error.h"
#include "test_util.h"

namespace spa::test {
namespace {

using body::SmplxModel;

// Expects from_arrays to throw with every one of `needles` in the message.
void expect_error(const body::SmplxArrays& arrays, const std::vector<std::string>& needles) {
  try {
    SmplxModel::from_arrays(arrays, "bad_model.npz");
    ADD_FAILURE() << "no error; expected one mentioning " << needles[0];
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("bad_model.npz"), std::string::npos) << msg;
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  }
}

TEST(SmplxLoad, WrongShapesNameKeyAndShapes) {
  const auto good = make_test_model().arrays;
  const int64_t V = good.at("v_template").size(0);
  auto a = good;
  a["shapedirs"] = torch::zeros({V + 1, 3, 400}, torch::kFloat64);
  expect_error(a, {"'shapedirs'", "(" + std::to_string(V + 1) + ", 3, 400)", "V=" + std::to_string(V)});
  a = good;
  a["posedirs"] = torch::zeros({V, 3, 480}, torch::kFloat64);
  expect_error(a, {"'posedirs'", "486"});
  a = good;
  a["J_regressor"] = torch::zeros({54, V}, torch::kFloat64);
  expect_error(a, {"'J_regressor'", "(54, "});
  a = good;
  a["weights"] = good.at("weights").narrow(1, 0, 54);
  expect_error(a, {"'weights'", "J=55"});
  a = good;
  a["kintree_table"] = good.at("kintree_table").narrow(1, 0, 24);
  expect_error(a, {"'kintree_table'", "(2, 24)"});
  a = good;
  a["hands_meanl"] = torch::zeros({15, 3}, torch::kFloat64);
  expect_error(a, {"'hands_meanl'", "(15, 3)", "(45,)"});
  a = good;
  a["lmk_bary_coords"] = torch::zeros({4, 3}, torch::kFloat64);
  expect_error(a, {"'lmk_bary_coords'", "(4, 3)"});
  a = good;
  a["f"] = good.at("f").clone();
  a["f"][0][1] = V;
  expect_error(a, {"'f'", std::to_string(V)});
}

TEST(SmplxLoad, MissingKeysAndWrongDtypes) {
  const auto good = make_test_model().arrays;
  auto a = good;
  a.erase("J_regressor");
  expect_error(a, {"missing key 'J_regressor'", "v_template"});
  a = good;
  a.erase("lmk_bary_coords");
  expect_error(a, {"'lmk_faces_idx'", "'lmk_bary_coords'"});
  a = good;
  a["kintree_table"] = good.at("kintree_table").to(torch::kFloat64);
  expect_error(a, {"'kintree_table'", "dtype", "integer"});
  a = good;
  a["v_template"] = good.at("v_template").to(torch::kLong);
  expect_error(a, {"'v_template'", "dtype", "float"});
  a = good;
  a["f"] = good.at("f").to(torch::kBool);
  expect_error(a, {"'f'", "dtype"});
}

TEST(SmplxLoad, BadValues) {
  const auto good = make_test_model().arrays;
  auto a = good;
  a["v_template"] = good.at("v_template").clone();
  a["v_template"][3][1] = std::nan("");
  expect_error(a, {"'v_template'", "NaN"});
  a = good;
  a["weights"] = good.at("weights") * 1.1;
  expect_error(a, {"'weights'", "sum"});
  a = good;
  a["kintree_table"] = good.at("kintree_table").clone();
  a["kintree_table"][0][4] = 30;
  expect_error(a, {"'kintree_table'", "joint 4", "parent 30"});
}

TEST(SmplxLoad, DataDrivenSizes) {
  TestModelOptions o;
  o.points_per_joint = 3;
  o.landmarks = false;
  auto tm = make_test_model(o);
  auto m = SmplxModel::from_arrays(tm.arrays, "small");
  EXPECT_EQ(m.num_vertices(), tm.arrays.at("v_template").size(0));
  EXPECT_EQ(m.num_faces(), tm.arrays.at("f").size(0));
  EXPECT_EQ(m.num_landmarks(), 0);
  EXPECT_EQ(m.forward(body::SmplxParams::zeros(1, 4, 2)).joints.size(1), 55);
  // float32 arrays and int32 indices load too (the dtypes vary between releases).
  auto a = tm.arrays;
  for (auto& [k, t] : a) t = t.is_floating_point() ? t.to(torch::kFloat32) : t.to(torch::kInt);
  auto m32 = SmplxModel::from_arrays(a, "f32");
  EXPECT_LT((m32.v_template() - m.v_template()).abs().max().item<float>(), 1e-6);
}

}  // namespace
}  // namespace spa::test
