#include "spa/io/read_budget.h"

#include <limits>

#include "spa/core/error.h"

namespace spa::io {

int64_t ReadBudget::limit(int64_t input_bytes) const {
  constexpr int64_t kMax = std::numeric_limits<int64_t>::max();
  if (input_bytes < 0) input_bytes = 0;
  if (per_input_byte > 0 && input_bytes > (kMax - allowance) / per_input_byte) return kMax;
  return per_input_byte * input_bytes + allowance;
}

ReadMeter::ReadMeter(const ReadBudget& budget, std::string name, int64_t input_bytes)
    : budget_(budget), name_(std::move(name)), input_(input_bytes), limit_(budget.limit(input_bytes)) {}

void ReadMeter::charge(int64_t bytes, const char* what) {
  if (bytes < 0) bytes = 0;
  if (bytes > limit_ - used_) exceeded(bytes > std::numeric_limits<int64_t>::max() - used_
                                           ? std::numeric_limits<int64_t>::max()
                                           : used_ + bytes,
                                       what);
  used_ += bytes;
}

void ReadMeter::charge(uint64_t count, uint64_t item_bytes, const char* what) {
  constexpr uint64_t kMax = static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
  if (item_bytes != 0 && count > kMax / item_bytes) exceeded(std::numeric_limits<int64_t>::max(), what);
  charge(static_cast<int64_t>(count * item_bytes), what);
}

void ReadMeter::exceeded(int64_t need, const char* what) const {
  SPA_THROW("{}: {} would take the {} reader past its memory budget: {} bytes needed, budget {} bytes ({} x {} "
            "input bytes + {} bytes allowance); the file is corrupt or hostile, or too large for this reader",
            name_, what, budget_.reader, need == std::numeric_limits<int64_t>::max() ? std::string("more than 2^63")
                                                                                      : std::to_string(need),
            limit_, budget_.per_input_byte, input_, budget_.allowance);
}

}  // namespace spa::io
