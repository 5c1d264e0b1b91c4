// Python pickles as X-Humans and SMPL-X .pkl files contain, read by a small pickle virtual machine
// that never executes code: only data opcodes are interpreted, and globals are restricted to a
// fixed list of data constructors (numpy arrays, dtypes and scalars; scipy.sparse csc/csr/coo
// matrices, made dense; old chumpy arrays, via their state's 'x'; sets, OrderedDict, bytes,
// bytearray). Any other global is an error naming module.name. Protocols 0-5, including
// protocol-5 buffers (PickleBuffer in-band as BYTEARRAY8, out-of-band via NEXT_BUFFER).
// The writer produces protocol-2 pickles of the same subset that Python's pickle.load reads.
// Budget (read_budget.h, kPickleBudget): 256 x (pickle + out-of-band buffer bytes) + 16 MiB of
// allocations and copies, charged as they happen (VM nodes, strings, stack / memo / container
// slots, BUILD and call copies, the decoded tree, in which each shared reference is a copy);
// time linear in the same. A FRAME longer than the bytes after it is an error, as in Python.
#pragma once
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "spa/io/npy.h"

namespace spa::io {

// A decoded Python value. Containers hold their elements by value (a deep tree: shared
// references in the pickle become copies). Python sets and frozensets become Lists.
class PyValue {
 public:
  enum class Kind { None, Bool, Int, Float, Str, Bytes, List, Tuple, Dict, Array };
  using List = std::vector<PyValue>;
  using Dict = std::vector<std::pair<PyValue, PyValue>>;  // insertion order, as Python keeps it

  PyValue() = default;  // None
  PyValue(bool b) : kind_(Kind::Bool), int_(b) {}
  PyValue(int v) : kind_(Kind::Int), int_(v) {}
  PyValue(int64_t v) : kind_(Kind::Int), int_(v) {}
  PyValue(uint64_t v);  // throws if above INT64_MAX
  PyValue(double v) : kind_(Kind::Float), float_(v) {}
  PyValue(const char* s) : kind_(Kind::Str), str_(s) {}
  PyValue(std::string s) : kind_(Kind::Str), str_(std::move(s)) {}  // UTF-8 text
  PyValue(NpyArray a);
  static PyValue make_bytes(std::string bytes);
  static PyValue make_list(List items = {});
  static PyValue make_tuple(List items = {});
  static PyValue make_dict(Dict items = {});

  Kind kind() const { return kind_; }
  const char* kind_name() const;
  bool is_none() const { return kind_ == Kind::None; }

  // Typed access; each throws spa::Error naming the actual kind on a mismatch.
  bool as_bool() const;                // Bool or Int
  int64_t as_int() const;              // Int, Bool, or a one-element integer array
  double as_float() const;             // Float, Int, Bool, or a one-element numeric array
  const std::string& as_str() const;   // Str or Bytes (Python 2 str pickles hold raw bytes)
  const NpyArray& as_array() const;    // Array
  const List& list() const;            // List or Tuple
  const Dict& dict() const;            // Dict
  size_t size() const;                 // elements of a List/Tuple/Dict, bytes of a Str/Bytes

  // Dict lookup by a Str or Bytes key; nullptr if this is not a Dict or the key is missing.
  const PyValue* get(const std::string& key) const;
  // As get(), but throws spa::Error listing the keys present.
  const PyValue& at(const std::string& key) const;
  std::vector<std::string> keys() const;  // the Str/Bytes keys of a Dict

  // Building values for write_pickle.
  void set(const std::string& key, PyValue value);  // Dict: replace or append
  void append(PyValue value);                         // List or Tuple

 private:
  Kind kind_ = Kind::None;
  int64_t int_ = 0;
  double float_ = 0;
  std::string str_;
  List items_;
  Dict dict_;
  std::shared_ptr<const NpyArray> array_;
};

struct PickleReadOptions {
  // Out-of-band buffers for protocol-5 NEXT_BUFFER opcodes (pickle.loads(..., buffers=...)).
  const std::vector<std::vector<uint8_t>>* buffers = nullptr;
};

// Decodes one pickle; `name` (usually the path) is used in errors. Throws spa::Error for malformed
// or truncated data, unsupported opcodes, any global outside the allowed list, and a pickle that
// would exceed kPickleBudget (before the allocation that would exceed it).
PyValue parse_pickle(const std::vector<uint8_t>& bytes, const std::string& name,
                     const PickleReadOptions& options = {});
PyValue parse_pickle(const uint8_t* bytes, size_t size, const std::string& name,
                     const PickleReadOptions& options = {});
PyValue read_pickle(const fs::path& path, const PickleReadOptions& options = {});

// Protocol-2 pickle of `value` (arrays via numpy.core.multiarray._reconstruct, bytes via
// _codecs.encode as Python 3 writes them at protocol 2). Arrays must have a supported dtype.
std::vector<uint8_t> serialize_pickle(const PyValue& value);
void write_pickle(const fs::path& path, const PyValue& value);  // atomic

}  // namespace spa::io
