#include "spa/body/parts.h"

#include "spa/core/error.h"

namespace spa::body {

namespace {
const char* const kPartNames[kNumParts] = {"head",      "body",       "left_arm", "right_arm",
                                           "left_hand", "right_hand", "left_leg", "right_leg"};
const char* const kJointNames[kNumSmplxJoints] = {
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "jaw",
    "left_eye", "right_eye", "left_index1", "left_index2", "left_index3", "left_middle1", "left_middle2",
    "left_middle3", "left_pinky1", "left_pinky2", "left_pinky3", "left_ring1", "left_ring2", "left_ring3",
    "left_thumb1", "left_thumb2", "left_thumb3", "right_index1", "right_index2", "right_index3",
    "right_middle1", "right_middle2", "right_middle3", "right_pinky1", "right_pinky2", "right_pinky3",
    "right_ring1", "right_ring2", "right_ring3", "right_thumb1", "right_thumb2", "right_thumb3"};
}  // namespace

const char* part_name(int part) {
  SPA_CHECK(part >= 0 && part < kNumParts, "part id {} out of range 0..{}", part, kNumParts - 1);
  return kPartNames[part];
}

const char* joint_name(int j) {
  SPA_CHECK(j >= 0 && j < kNumSmplxJoints, "joint id {} out of range 0..{}", j, kNumSmplxJoints - 1);
  return kJointNames[j];
}

int part_of_joint(int j) {
  SPA_CHECK(j >= 0 && j < kNumSmplxJoints, "joint id {} out of range 0..{}", j, kNumSmplxJoints - 1);
  // docs/METHOD.md section 12, "The 8 semantic parts".
  static const int table[kNumSmplxJoints] = {
      1, 6, 7, 1, 6, 7, 1, 6, 7, 1, 6, 7,  // 0..11: pelvis, hips, spine1, knees, spine2, ankles, spine3, feet
      0, 1, 1, 0,                          // 12 neck, 13/14 collars, 15 head
      2, 3, 2, 3, 4, 5,                    // 16..21 shoulders, elbows, wrists
      0, 0, 0,                             // 22 jaw, 23/24 eyes
      4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4,  // 25..39 left hand
      5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5};  // 40..54 right hand
  return table[j];
}

int mirror_joint(int j) {
  SPA_CHECK(j >= 0 && j < kNumSmplxJoints, "joint id {} out of range 0..{}", j, kNumSmplxJoints - 1);
  static const int pairs[][2] = {{1, 2}, {4, 5}, {7, 8}, {10, 11}, {13, 14}, {16, 17},
                                 {18, 19}, {20, 21}, {23, 24}};
  for (const auto& p : pairs) {
    if (j == p[0]) return p[1];
    if (j == p[1]) return p[0];
  }
  if (j >= 25 && j < 40) return j + 15;
  if (j >= 40) return j - 15;
  return j;  // pelvis, spine, neck, head, jaw
}

std::vector<int> parse_part_names(const std::string& csv) {
  std::vector<int> out;
  size_t start = 0;
  while (start <= csv.size()) {
    size_t end = csv.find(',', start);
    if (end == std::string::npos) end = csv.size();
    std::string name = csv.substr(start, end - start);
    while (!name.empty() && name.front() == ' ') name.erase(name.begin());
    while (!name.empty() && name.back() == ' ') name.pop_back();
    if (!name.empty()) {
      int found = -1;
      for (int p = 0; p < kNumParts; ++p)
        if (name == kPartNames[p]) found = p;
      if (found < 0) {
        std::string valid;
        for (int p = 0; p < kNumParts; ++p) valid += (p ? ", " : "") + std::string(kPartNames[p]);
        SPA_THROW("unknown body part '{}'; valid parts: {}", name, valid);
      }
      out.push_back(found);
    }
    start = end + 1;
  }
  return out;
}

std::vector<int> vertex_parts_from_weights(const MatXf& weights) {
  SPA_CHECK(weights.cols() == kNumSmplxJoints, "vertex_parts_from_weights: weights have {} columns, expected {}",
            weights.cols(), kNumSmplxJoints);
  std::vector<int> parts(weights.rows());
  for (Eigen::Index v = 0; v < weights.rows(); ++v) {
    float sum[kNumParts] = {};
    for (int j = 0; j < kNumSmplxJoints; ++j) sum[part_of_joint(j)] += weights(v, j);
    int best = 0;
    for (int p = 1; p < kNumParts; ++p)
      if (sum[p] > sum[best]) best = p;
    parts[v] = best;
  }
  return parts;
}

std::vector<int> hand_vertex_ids(const std::vector<int>& vertex_parts) {
  std::vector<int> ids;
  for (size_t v = 0; v < vertex_parts.size(); ++v)
    if (vertex_parts[v] == 4 || vertex_parts[v] == 5) ids.push_back(static_cast<int>(v));
  return ids;
}

std::vector<int> face_vertex_ids(const MatXf& weights, const MatX3f& v_template, float head_z) {
  std::vector<int> ids;
  for (Eigen::Index v = 0; v < weights.rows(); ++v) {
    const float head = weights(v, 15) + weights(v, 22) + weights(v, 23) + weights(v, 24);  // float32, in this order
    if (head >= 0.5f && v_template(v, 2) > head_z) ids.push_back(static_cast<int>(v));
  }
  return ids;
}

std::array<uint8_t, 3> part_color(int part) {
  static const std::array<uint8_t, 3> colors[kNumParts] = {
      {{230, 159, 0}},  {{86, 180, 233}}, {{0, 158, 115}},  {{240, 228, 66}},
      {{0, 114, 178}},  {{213, 94, 0}},   {{204, 121, 167}}, {{120, 120, 120}}};
  SPA_CHECK(part >= 0 && part < kNumParts, "part id {} out of range 0..{}", part, kNumParts - 1);
  return colors[part];
}

}  // namespace spa::body
