// Memory and time budgets of the file readers. Every reader (pickle, npy, npz, PLY, OBJ, images)
// may allocate at most `per_input_byte` x (bytes of input) + `allowance` bytes while decoding one
// file; its time is linear in the same quantity, because each unit of work it does is charged
// (or bounded by a check against the bytes present). A file that would need more is rejected
// with spa::Error naming the file, the budget and what it would have needed, before the
// allocation is made. The figures (why each constant is what it is):
//
//   reader  per input byte  allowance  what is charged
//   pickle  256             16 MiB     every VM node (~100 B, one per opcode at most), string,
//                                      stack / memo / container slot, copy made by BUILD, DUP-ed
//                                      copies of containers in calls, and the decoded tree
//                                      (shared references become copies there, counted each time)
//   npy     1               1 MiB      the element data (checked against the bytes present)
//   npz     2064            1 MiB      inflated members (DEFLATE's 1032:1 at most) and their
//                                      decoded copies
//   ply     48              16 MiB     vertex attributes and triangles (a polygon of c indices
//                                      becomes c - 2 triangles)
//   obj     64              16 MiB     v / vt / vn / f records and the triangles of each polygon
//   image   64              256 MiB    decoded pixels x 3 (ours and stb's working copies); the
//                                      allowance admits a 4096 x 4096 RGBA texture (192 MiB
//                                      charged) from a file of any size
//
// Out-of-band pickle buffers count as input. Resident memory can exceed the charged bytes by
// malloc's rounding and std::vector's growth slack (at most 2x for the slots charged).
#pragma once
#include <cstdint>
#include <string>

namespace spa::io {

struct ReadBudget {
  const char* reader;      // "pickle", "npy", ...
  int64_t per_input_byte;  // bytes the reader may allocate per byte of input
  int64_t allowance;       // plus this many bytes for any file
  // per_input_byte * input_bytes + allowance, saturating at INT64_MAX.
  int64_t limit(int64_t input_bytes) const;
};

inline constexpr ReadBudget kPickleBudget{"pickle", 256, int64_t(16) << 20};
inline constexpr ReadBudget kNpyBudget{"npy", 1, int64_t(1) << 20};
inline constexpr ReadBudget kNpzBudget{"npz", 2064, int64_t(1) << 20};
inline constexpr ReadBudget kPlyBudget{"ply", 48, int64_t(16) << 20};
inline constexpr ReadBudget kObjBudget{"obj", 64, int64_t(16) << 20};
inline constexpr ReadBudget kImageBudget{"image", 64, int64_t(256) << 20};

// Counts what one reader allocates for one file; charge() throws spa::Error
//   "<name>: <what> would take the <reader> reader past its budget: <used + bytes> bytes needed,
//    budget <limit> bytes (<per_input_byte> x <input> input bytes + <allowance> bytes)"
// before the caller allocates.
class ReadMeter {
 public:
  ReadMeter(const ReadBudget& budget, std::string name, int64_t input_bytes);
  void charge(int64_t bytes, const char* what);
  // As charge(), for `count` items of `item_bytes` each (overflow-safe).
  void charge(uint64_t count, uint64_t item_bytes, const char* what);
  int64_t used() const { return used_; }
  int64_t limit() const { return limit_; }
  const std::string& name() const { return name_; }

 private:
  [[noreturn]] void exceeded(int64_t need, const char* what) const;
  ReadBudget budget_;
  std::string name_;
  int64_t input_ = 0, limit_ = 0, used_ = 0;
};

}  // namespace spa::io
