#include "spa/train/checkpoint.h"

#include "spa/core/error.h"
#include "spa/core/fs.h"

namespace spa::train {

constexpr int kCheckpointVersion = 1;

void write_checkpoint(const fs::path& path, const CheckpointState& s) {
  torch::serialize::OutputArchive ar;
  Json meta{{"version", kCheckpointVersion}, {"stage", s.stage},     {"step", s.step},
            {"options", s.options},          {"seconds", s.seconds}, {"has_optimizer", s.optimizer != nullptr}};
  ar.write("meta", c10::IValue(meta.dump()));
  ar.write("log_csv", c10::IValue(s.log_csv));
  std::string names;
  for (const auto& [k, t] : s.tensors) {
    ar.write("tensor/" + k, t.detach().cpu());
    names += k + "\n";
  }
  ar.write("tensor_names", c10::IValue(names));
  for (const auto& [k, m] : s.modules) {
    torch::serialize::OutputArchive sub;
    m->save(sub);
    ar.write("module/" + k, sub);
  }
  if (s.optimizer) {
    torch::serialize::OutputArchive sub;
    s.optimizer->save(sub);
    ar.write("optimizer", sub);
  }
  write_file_atomic(path, [&](const fs::path& tmp) { ar.save_to(tmp.string()); });
}

CheckpointState read_checkpoint(const fs::path& path, const std::map<std::string, torch::nn::Module*>& modules) {
  torch::serialize::InputArchive ar;
  // Read through read_file_bytes (regular files only: a FIFO named checkpoint.pt would block).
  const auto bytes = read_file_bytes(path);
  try {
    ar.load_from(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  } catch (const std::exception& e) {
    SPA_THROW("cannot read checkpoint '{}' ({}): delete it to start over", path.string(), e.what());
  }
  CheckpointState s;
  c10::IValue v;
  ar.read("meta", v);
  const Json meta = Json::parse(v.toStringRef());
  SPA_CHECK(meta.value("version", -1) == kCheckpointVersion, "checkpoint '{}' has version {}, this spa writes {}",
            path.string(), meta.value("version", -1), kCheckpointVersion);
  s.stage = meta.at("stage").get<int>();
  s.step = meta.at("step").get<int64_t>();
  s.options = meta.at("options");
  s.seconds = meta.value("seconds", 0.0);
  s.has_optimizer = meta.value("has_optimizer", false);
  ar.read("log_csv", v);
  s.log_csv = v.toStringRef();
  ar.read("tensor_names", v);
  const std::string names = v.toStringRef();
  size_t pos = 0;
  while (pos < names.size()) {
    const size_t e = names.find('\n', pos);
    const std::string k = names.substr(pos, e - pos);
    torch::Tensor t;
    ar.read("tensor/" + k, t);
    s.tensors[k] = t;
    pos = e + 1;
  }
  for (const auto& [k, m] : modules) {
    torch::serialize::InputArchive sub;
    SPA_CHECK(ar.try_read("module/" + k, sub), "checkpoint '{}' has no network '{}'", path.string(), k);
    try {
      m->load(sub);
    } catch (const std::exception& e) {
      SPA_THROW("checkpoint '{}': network '{}' does not match the configured one ({})", path.string(), k, e.what());
    }
    s.modules[k] = m;
  }
  return s;
}

void load_optimizer(const fs::path& path, torch::optim::Optimizer& optimizer) {
  torch::serialize::InputArchive ar;
  const auto bytes = read_file_bytes(path);
  ar.load_from(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  torch::serialize::InputArchive sub;
  SPA_CHECK(ar.try_read("optimizer", sub), "checkpoint '{}' has no optimizer state", path.string());
  optimizer.load(sub);
}

}  // namespace spa::train
