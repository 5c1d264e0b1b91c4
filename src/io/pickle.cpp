#include "spa/io/pickle.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <unordered_map>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/io/read_budget.h"
#include "npy_header.h"

namespace spa::io {

// ------------------------------------------------------------------------------------------
// PyValue

PyValue::PyValue(NpyArray a) : kind_(Kind::Array), array_(std::make_shared<const NpyArray>(std::move(a))) {}
PyValue::PyValue(uint64_t v) : kind_(Kind::Int), int_(static_cast<int64_t>(v)) {
  SPA_CHECK(v <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max()), "PyValue: integer {} exceeds int64", v);
}
PyValue PyValue::make_bytes(std::string bytes) {
  PyValue v(std::move(bytes));
  v.kind_ = Kind::Bytes;
  return v;
}
PyValue PyValue::make_list(List items) {
  PyValue v;
  v.kind_ = Kind::List;
  v.items_ = std::move(items);
  return v;
}
PyValue PyValue::make_tuple(List items) {
  PyValue v = make_list(std::move(items));
  v.kind_ = Kind::Tuple;
  return v;
}
PyValue PyValue::make_dict(Dict items) {
  PyValue v;
  v.kind_ = Kind::Dict;
  v.dict_ = std::move(items);
  return v;
}

const char* PyValue::kind_name() const {
  static const char* const names[] = {"None", "bool",  "int",   "float", "str",
                                      "bytes", "list", "tuple", "dict", "numpy array"};  // in Kind order
  static_assert(std::size(names) == static_cast<size_t>(Kind::Array) + 1);
  return names[static_cast<int>(kind_)];
}

bool PyValue::as_bool() const {
  SPA_CHECK(kind_ == Kind::Bool || kind_ == Kind::Int, "expected a bool, got a {}", kind_name());
  return int_ != 0;
}
int64_t PyValue::as_int() const {
  if (kind_ == Kind::Int || kind_ == Kind::Bool) return int_;
  if (kind_ == Kind::Array && array_->numel() == 1 && (array_->kind() == 'i' || array_->kind() == 'u' ||
                                                        array_->kind() == 'b'))
    return array_->to_vector<int64_t>()[0];
  SPA_THROW("expected an int, got a {}{}", kind_name(), kind_ == Kind::Array ? " of dtype " + array_->descr : "");
}
double PyValue::as_float() const {
  if (kind_ == Kind::Float) return float_;
  if (kind_ == Kind::Int || kind_ == Kind::Bool) return static_cast<double>(int_);
  if (kind_ == Kind::Array && array_->numel() == 1 && !array_->is_object()) return array_->to_vector<double>()[0];
  SPA_THROW("expected a number, got a {}{}", kind_name(),
            kind_ == Kind::Array ? " of shape " + array_->shape_str() : "");
}
const std::string& PyValue::as_str() const {
  SPA_CHECK(kind_ == Kind::Str || kind_ == Kind::Bytes, "expected a str, got a {}", kind_name());
  return str_;
}
const NpyArray& PyValue::as_array() const {
  SPA_CHECK(kind_ == Kind::Array, "expected a numpy array, got a {}", kind_name());
  return *array_;
}
const PyValue::List& PyValue::list() const {
  SPA_CHECK(kind_ == Kind::List || kind_ == Kind::Tuple, "expected a list or tuple, got a {}", kind_name());
  return items_;
}
const PyValue::Dict& PyValue::dict() const {
  SPA_CHECK(kind_ == Kind::Dict, "expected a dict, got a {}", kind_name());
  return dict_;
}
size_t PyValue::size() const {
  switch (kind_) {
    case Kind::List:
    case Kind::Tuple: return items_.size();
    case Kind::Dict: return dict_.size();
    case Kind::Str:
    case Kind::Bytes: return str_.size();
    default: SPA_THROW("a {} has no size", kind_name());
  }
}
const PyValue* PyValue::get(const std::string& key) const {
  if (kind_ != Kind::Dict) return nullptr;
  for (const auto& [k, v] : dict_)
    if ((k.kind_ == Kind::Str || k.kind_ == Kind::Bytes) && k.str_ == key) return &v;
  return nullptr;
}
std::vector<std::string> PyValue::keys() const {
  std::vector<std::string> out;
  for (const auto& kv : dict()) {
    const PyValue& k = kv.first;
    if (k.kind_ == Kind::Str || k.kind_ == Kind::Bytes) out.push_back(k.str_);
  }
  return out;
}
const PyValue& PyValue::at(const std::string& key) const {
  const PyValue* v = get(key);
  if (v) return *v;
  SPA_CHECK(kind_ == Kind::Dict, "expected a dict with key '{}', got a {}", key, kind_name());
  std::string present;
  for (const auto& k : keys()) present += (present.empty() ? "" : ", ") + k;
  SPA_THROW("key '{}' not found (keys: {})", key, present);
}
void PyValue::set(const std::string& key, PyValue value) {
  SPA_CHECK(kind_ == Kind::Dict, "set('{}'): not a dict but a {}", key, kind_name());
  for (auto& [k, v] : dict_)
    if ((k.kind_ == Kind::Str || k.kind_ == Kind::Bytes) && k.str_ == key) {
      v = std::move(value);
      return;
    }
  dict_.emplace_back(PyValue(key), std::move(value));
}
void PyValue::append(PyValue value) {
  SPA_CHECK(kind_ == Kind::List || kind_ == Kind::Tuple, "append: not a list but a {}", kind_name());
  items_.push_back(std::move(value));
}

// ------------------------------------------------------------------------------------------
// Reader: a pickle VM over an arena of nodes (indices, so cycles and deep nesting cannot leak or
// overflow the stack on destruction). Nodes are turned into PyValues only at the end, because
// numpy arrays, dtypes and objects receive their state (BUILD) after they were memoised.

namespace {

using NodeId = uint32_t;
constexpr NodeId kNone = std::numeric_limits<NodeId>::max();

enum class NK : uint8_t { None, Bool, Int, Float, Str, Bytes, List, Tuple, Dict, Global, Object };

struct Node {
  NK kind = NK::None;
  int64_t i = 0;
  double f = 0;
  std::string s;                // Str / Bytes payload; Global: canonical "module.name"
  std::vector<NodeId> items;    // List / Tuple elements; Dict: key, value, key, value, ...
  NodeId callable = kNone;      // Object: the Global it was made from
  NodeId args = kNone;          // Object: constructor arguments (Tuple)
  NodeId state = kNone;         // Object: BUILD state
};

const char* nk_name(NK k) {
  static const char* const names[] = {"None", "bool",  "int",  "float",  "str",   "bytes",
                                      "list", "tuple", "dict", "global", "object"};  // in NK order
  static_assert(std::size(names) == static_cast<size_t>(NK::Object) + 1);
  return names[static_cast<int>(k)];
}

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }

// Maps module aliases to one spelling: Python 2 names and numpy 2's numpy._core.
std::string canonical_module(std::string m) {
  if (m == "__builtin__") return "builtins";
  if (m == "copy_reg") return "copyreg";
  if (starts_with(m, "numpy._core")) return "numpy.core" + m.substr(11);
  if (m == "numpy.core._multiarray_umath") return "numpy.core.multiarray";
  return m;
}

const char* const kSparseNames[] = {"csc_matrix", "csr_matrix", "coo_matrix", "csc_array", "csr_array", "coo_array"};

// The allow-list: data constructors only. Returns "" if the global is not allowed.
std::string allowed_global(const std::string& module_in, const std::string& name) {
  const std::string m = canonical_module(module_in);
  const std::string full = m + "." + name;
  static const char* const exact[] = {
      "numpy.core.multiarray._reconstruct", "numpy.ndarray", "numpy.dtype", "numpy.core.multiarray.scalar",
      "numpy.core.numeric._frombuffer", "numpy.core.multiarray.ndarray", "numpy.core.multiarray.dtype",
      "builtins.set", "builtins.frozenset", "builtins.bytearray", "builtins.bytes", "builtins.list",
      "builtins.dict", "builtins.tuple", "builtins.object", "copyreg._reconstructor", "collections.OrderedDict",
      "_codecs.encode"};
  for (const char* e : exact)
    if (full == e) {
      if (full == "numpy.core.multiarray.ndarray") return "numpy.ndarray";
      if (full == "numpy.core.multiarray.dtype") return "numpy.dtype";
      return full;
    }
  if (m == "scipy.sparse" || starts_with(m, "scipy.sparse."))
    for (const char* s : kSparseNames)
      if (name == s) return full;
  if (m == "chumpy" || starts_with(m, "chumpy.")) return full;
  return "";
}

// UTF-8 text -> latin-1 bytes (what _codecs.encode(s, 'latin1') returns); false if a code point > 255.
bool utf8_to_latin1(const std::string& in, std::string& out) {
  out.clear();
  out.reserve(in.size());
  for (size_t i = 0; i < in.size();) {
    const auto c = static_cast<unsigned char>(in[i]);
    if (c < 0x80) {
      out += static_cast<char>(c);
      ++i;
    } else if ((c & 0xE0) == 0xC0 && i + 1 < in.size()) {
      const unsigned cp = ((c & 0x1F) << 6) | (static_cast<unsigned char>(in[i + 1]) & 0x3F);
      if (cp > 0xFF) return false;
      out += static_cast<char>(cp);
      i += 2;
    } else {
      return false;
    }
  }
  return true;
}

void append_utf8(std::string& out, uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | ((cp >> 18) & 0x07));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

std::string latin1_to_utf8(const std::string& in) {
  std::string out;
  out.reserve(in.size());
  for (unsigned char c : in) append_utf8(out, c);
  return out;
}

class Vm {
 public:
  Vm(const uint8_t* p, size_t n, const std::string& name, const PickleReadOptions& o)
      : p_(p), n_(n), name_(name), opt_(o), meter_(kPickleBudget, name, input_bytes(n, o)) {}

  PyValue run() {
    const NodeId root = execute();
    return convert(root, 0);
  }

  // What the budget is proportional to: the pickle and its out-of-band buffers.
  static int64_t input_bytes(size_t n, const PickleReadOptions& o) {
    int64_t total = static_cast<int64_t>(n);
    if (o.buffers)
      for (const auto& b : *o.buffers) total += static_cast<int64_t>(b.size());
    return total;
  }

 private:
  // ---- errors and input -------------------------------------------------------------------
  template <class... A>
  [[noreturn]] void fail(fmt::format_string<A...> f, A&&... a) const {
    SPA_THROW("{}: invalid or unsupported pickle at byte {} (opcode 0x{:02x}): {}", name_, op_pos_, op_,
              fmt::format(f, std::forward<A>(a)...));
  }
  void need(size_t k) {
    if (k > n_ - pos_) fail("truncated: {} more bytes needed, {} left", k, n_ - pos_);
  }
  uint8_t u8() {
    need(1);
    return p_[pos_++];
  }
  uint64_t uint_le(int bytes) {
    need(bytes);
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(p_[pos_ + i]) << (8 * i);
    pos_ += bytes;
    return v;
  }
  std::string take(uint64_t len) {
    if (len > n_ - pos_) fail("truncated: a {}-byte string, {} bytes left", len, n_ - pos_);
    std::string s(reinterpret_cast<const char*>(p_ + pos_), static_cast<size_t>(len));
    pos_ += static_cast<size_t>(len);
    return s;
  }
  std::string line() {
    const size_t start = pos_;
    while (pos_ < n_ && p_[pos_] != '\n') ++pos_;
    if (pos_ >= n_) fail("truncated: unterminated text line");
    std::string s(reinterpret_cast<const char*>(p_ + start), pos_ - start);
    ++pos_;
    if (!s.empty() && s.back() == '\r') s.pop_back();
    return s;
  }

  // ---- nodes and the stack ----------------------------------------------------------------
  NodeId make(NK k) {
    if (nodes_.size() >= std::numeric_limits<NodeId>::max() - 1) fail("too many objects");
    charge(sizeof(Node), "an object");
    nodes_.emplace_back();
    nodes_.back().kind = k;
    return static_cast<NodeId>(nodes_.size() - 1);
  }
  NodeId make_int(int64_t v, NK k = NK::Int) {
    const NodeId id = make(k);
    nodes_[id].i = v;
    return id;
  }
  NodeId make_float(double v) {
    const NodeId id = make(NK::Float);
    nodes_[id].f = v;
    return id;
  }
  NodeId make_str(std::string s, NK k) {
    charge(s.size(), "a string");
    const NodeId id = make(k);
    nodes_[id].s = std::move(s);
    return id;
  }
  NodeId make_seq(NK k, std::vector<NodeId> items) {
    charge_slots(items.size(), "a container");
    const NodeId id = make(k);
    nodes_[id].items = std::move(items);
    return id;
  }
  void push(NodeId id) {
    charge_slots(1, "the stack");
    stack_.push_back(id);
  }
  NodeId top() {
    if (stack_.size() <= (marks_.empty() ? 0 : marks_.back())) fail("stack underflow");
    return stack_.back();
  }
  NodeId pop() {
    const NodeId id = top();
    stack_.pop_back();
    return id;
  }
  std::vector<NodeId> pop_mark() {
    if (marks_.empty()) fail("no MARK on the stack");
    const size_t m = marks_.back();
    marks_.pop_back();
    charge_slots(stack_.size() - m, "the items above a MARK");
    std::vector<NodeId> items(stack_.begin() + static_cast<std::ptrdiff_t>(m), stack_.end());
    stack_.resize(m);
    return items;
  }
  Node& node(NodeId id) { return nodes_[id]; }
  const std::string& global_of(NodeId id) {
    if (node(id).kind != NK::Global) fail("expected a class or function, got a {}", nk_name(node(id).kind));
    return node(id).s;
  }

  NodeId global(const std::string& module, const std::string& name) {
    const std::string g = allowed_global(module, name);
    if (g.empty())
      fail("global '{}.{}' is not allowed (only numpy arrays/dtypes/scalars, scipy.sparse matrices, chumpy "
           "arrays and plain containers are decoded; pickled code is never executed)",
           module, name);
    return make_str(g, NK::Global);
  }

  void dict_set(NodeId d, NodeId k, NodeId v) {
    if (node(d).kind != NK::Dict) fail("SETITEM on a {} (expected a dict)", nk_name(node(d).kind));
    charge_slots(2, "a dict item");
    node(d).items.push_back(k);
    node(d).items.push_back(v);
  }

  std::string bytes_of(NodeId id, const char* what) {
    const Node& x = node(id);
    if (x.kind != NK::Bytes && x.kind != NK::Str) fail("{} must be bytes, got a {}", what, nk_name(x.kind));
    return x.s;
  }

  std::string encode(const std::string& text, const std::string& encoding) {
    std::string e = encoding;
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
    if (e == "latin1" || e == "latin-1" || e == "iso-8859-1" || e == "iso8859-1") {
      std::string out;
      if (!utf8_to_latin1(text, out)) fail("_codecs.encode: text is not representable in latin-1");
      return out;
    }
    if (e == "utf-8" || e == "utf8") return text;
    fail("_codecs.encode: unsupported encoding '{}'", encoding);
  }

  // Calls that build plain data directly; everything else becomes an Object resolved at the end.
  NodeId call(NodeId fn, NodeId args_id, bool newobj) {
    const std::string g = global_of(fn);
    if (node(args_id).kind != NK::Tuple && node(args_id).kind != NK::List)
      fail("arguments of {} must be a tuple, got a {}", g, nk_name(node(args_id).kind));
    // Calls copy their arguments (and list(x), dict(x), bytes(x) copy x); each copy is charged,
    // so a few bytes of REDUCEs cannot copy a big memoised string or list over and over.
    charge_slots(node(args_id).items.size(), "call arguments");
    const std::vector<NodeId> args = node(args_id).items;
    const size_t na = args.size();
    if (g == "builtins.set" || g == "builtins.frozenset" || g == "builtins.list" || g == "builtins.tuple") {
      const NK k = g == "builtins.tuple" ? NK::Tuple : NK::List;
      if (na == 0 || newobj) return make_seq(k, {});
      const NK ak = node(args[0]).kind;
      if (ak != NK::List && ak != NK::Tuple) fail("{}() of a {} is not supported", g, nk_name(ak));
      return make_seq(k, node(args[0]).items);
    }
    if (g == "builtins.dict" || g == "collections.OrderedDict") {
      const NodeId d = make(NK::Dict);
      if (na == 0 || newobj) return d;
      const NodeId src = args[0];
      if (node(src).kind == NK::Dict) {
        charge_slots(node(src).items.size(), "a dict copy");
        node(d).items = node(src).items;
      } else if (node(src).kind == NK::List || node(src).kind == NK::Tuple) {
        charge_slots(node(src).items.size(), "a dict's (key, value) pairs");
        const std::vector<NodeId> pairs = node(src).items;
        for (NodeId pr : pairs) {
          const Node& q = node(pr);
          if ((q.kind != NK::Tuple && q.kind != NK::List) || q.items.size() != 2)
            fail("{}() expects (key, value) pairs", g);
          const NodeId k = q.items[0], v = q.items[1];
          dict_set(d, k, v);
        }
      } else {
        fail("{}() of a {} is not supported", g, nk_name(node(src).kind));
      }
      return d;
    }
    if (g == "builtins.bytes" || g == "builtins.bytearray") {
      if (na == 0) return make_str("", NK::Bytes);
      if (na == 2 && node(args[0]).kind == NK::Str && node(args[1]).kind == NK::Str) {
        charge(node(args[0]).s.size(), "an encoded string");
        return make_str(encode(node(args[0]).s, node(args[1]).s), NK::Bytes);
      }
      if (node(args[0]).kind == NK::Bytes) return make_str(node(args[0]).s, NK::Bytes);
      if (node(args[0]).kind == NK::List) {
        charge(node(args[0]).items.size(), "bytes of a list");
        std::string out;
        for (NodeId e : node(args[0]).items) {
          if (node(e).kind != NK::Int || node(e).i < 0 || node(e).i > 255) fail("{}() of a non-byte list", g);
          out += static_cast<char>(node(e).i);
        }
        return make_str(std::move(out), NK::Bytes);
      }
      fail("{}() with these arguments is not supported", g);
    }
    if (g == "_codecs.encode") {
      if (na < 1 || na > 2 || node(args[0]).kind != NK::Str || (na == 2 && node(args[1]).kind != NK::Str))
        fail("_codecs.encode expects (str, encoding)");
      charge(node(args[0]).s.size(), "an encoded string");
      return make_str(encode(node(args[0]).s, na == 2 ? node(args[1]).s : "utf-8"), NK::Bytes);
    }
    if (g == "copyreg._reconstructor") {
      // copyreg._reconstructor(cls, base, state): object.__new__(cls) for protocol 0/1 pickles.
      if (na != 3) fail("copyreg._reconstructor expects 3 arguments, got {}", na);
      const NodeId cls = args[0];
      global_of(cls);
      const std::string& cg = node(cls).s;
      if (cg == "collections.OrderedDict" || cg == "builtins.dict") return make(NK::Dict);
      if (cg == "builtins.list" || cg == "builtins.set") return make(NK::List);
      const NodeId o = make(NK::Object);
      node(o).callable = cls;
      node(o).args = make_seq(NK::Tuple, {});
      return o;
    }
    const NodeId o = make(NK::Object);
    node(o).callable = fn;
    node(o).args = args_id;
    return o;
  }

  int64_t parse_long_bytes(const std::string& b) {
    if (b.empty()) return 0;
    if (b.size() > 8) {
      const uint8_t sign = (static_cast<uint8_t>(b[7]) & 0x80) ? 0xFF : 0x00;
      for (size_t i = 8; i < b.size(); ++i)
        if (static_cast<uint8_t>(b[i]) != sign) fail("integer of {} bytes does not fit int64", b.size());
    }
    uint64_t v = 0;
    const size_t k = std::min<size_t>(b.size(), 8);
    for (size_t i = 0; i < k; ++i) v |= static_cast<uint64_t>(static_cast<uint8_t>(b[i])) << (8 * i);
    if (k < 8 && (static_cast<uint8_t>(b[k - 1]) & 0x80)) v |= ~uint64_t(0) << (8 * k);
    return static_cast<int64_t>(v);
  }

  int64_t parse_int_text(std::string s) {
    if (!s.empty() && s.back() == 'L') s.pop_back();
    if (s.empty()) fail("empty integer literal");
    size_t i = 0;
    bool neg = false;
    if (s[0] == '-' || s[0] == '+') {
      neg = s[0] == '-';
      i = 1;
    }
    if (i >= s.size()) fail("bad integer literal '{}'", s);
    uint64_t v = 0;
    for (; i < s.size(); ++i) {
      if (s[i] < '0' || s[i] > '9') fail("bad integer literal '{}'", s);
      if (v > (std::numeric_limits<uint64_t>::max() - 9) / 10) fail("integer literal '{}' too large", s);
      v = v * 10 + static_cast<uint64_t>(s[i] - '0');
    }
    if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()) + (neg ? 1 : 0))
      fail("integer literal '{}' does not fit int64", s);
    return neg ? static_cast<int64_t>(0 - v) : static_cast<int64_t>(v);
  }

  // Python 2 repr of a str: 'abc' or "abc" with backslash escapes.
  std::string parse_string_repr(const std::string& s) {
    if (s.size() < 2 || (s[0] != '\'' && s[0] != '"') || s.back() != s[0]) fail("bad STRING literal");
    std::string out;
    for (size_t i = 1; i + 1 < s.size(); ++i) {
      if (s[i] != '\\') {
        out += s[i];
        continue;
      }
      if (++i + 1 > s.size() - 1) fail("bad escape in STRING literal");
      const char c = s[i];
      switch (c) {
        case 'n': out += '\n'; break;
        case 't': out += '\t'; break;
        case 'r': out += '\r'; break;
        case '0': out += '\0'; break;
        case '\\': out += '\\'; break;
        case '\'': out += '\''; break;
        case '"': out += '"'; break;
        case 'x': {
          if (i + 2 >= s.size() - 0) fail("bad \\x escape");
          const std::string h = s.substr(i + 1, 2);
          if (!std::isxdigit(static_cast<unsigned char>(h[0])) || !std::isxdigit(static_cast<unsigned char>(h[1])))
            fail("bad \\x escape");
          out += static_cast<char>(std::stoi(h, nullptr, 16));
          i += 2;
          break;
        }
        default: out += '\\'; out += c;
      }
    }
    return out;
  }

  // raw-unicode-escape (UNICODE opcode): bytes are latin-1, plus \uXXXX and \UXXXXXXXX.
  std::string parse_raw_unicode(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
      if (s[i] == '\\' && i + 1 < s.size() && (s[i + 1] == 'u' || s[i + 1] == 'U')) {
        const size_t len = s[i + 1] == 'u' ? 4 : 8;
        if (i + 2 + len > s.size()) fail("bad \\u escape");
        uint32_t cp = 0;
        for (size_t k = 0; k < len; ++k) {
          const char h = s[i + 2 + k];
          if (!std::isxdigit(static_cast<unsigned char>(h))) fail("bad \\u escape");
          cp = cp * 16 + static_cast<uint32_t>(std::isdigit(static_cast<unsigned char>(h)) ? h - '0'
                                                                                            : (std::tolower(h) - 'a' + 10));
        }
        if (cp > 0x10FFFF) fail("bad code point in \\U escape");
        append_utf8(out, cp);
        i += 1 + len;
      } else {
        append_utf8(out, static_cast<unsigned char>(s[i]));
      }
    }
    return out;
  }

  NodeId execute() {
    while (true) {
      op_pos_ = pos_;
      op_ = 0;
      op_ = u8();
      switch (op_) {
        case 0x80: {  // PROTO
          const int v = u8();
          if (v > 5) fail("pickle protocol {} is newer than 5", v);
          break;
        }
        case 0x95: {  // FRAME: the length is checked (as Python does), frames are not buffered
          const uint64_t len = uint_le(8);
          if (len > n_ - pos_) fail("FRAME of {} bytes, but only {} bytes follow", len, n_ - pos_);
          break;
        }
        case '.': {                    // STOP
          if (stack_.empty()) fail("STOP with an empty stack");
          return stack_.back();
        }
        case '(': marks_.push_back(stack_.size()); break;
        case '0': pop(); break;
        case '1': pop_mark(); break;
        case '2': push(top()); break;
        case 'N': push(make(NK::None)); break;
        case 0x88: push(make_int(1, NK::Bool)); break;
        case 0x89: push(make_int(0, NK::Bool)); break;
        case 'I': {
          const std::string s = line();
          if (s == "01" || s == "00") push(make_int(s == "01", NK::Bool));
          else push(make_int(parse_int_text(s)));
          break;
        }
        case 'J': push(make_int(static_cast<int32_t>(uint_le(4)))); break;
        case 'K': push(make_int(u8())); break;
        case 'M': push(make_int(static_cast<int64_t>(uint_le(2)))); break;
        case 'L': push(make_int(parse_int_text(line()))); break;
        case 0x8a: push(make_int(parse_long_bytes(take(u8())))); break;
        case 0x8b: {
          const int64_t len = static_cast<int32_t>(uint_le(4));
          if (len < 0) fail("negative LONG4 length");
          push(make_int(parse_long_bytes(take(static_cast<uint64_t>(len)))));
          break;
        }
        case 'F': {
          const std::string s = line();
          char* end = nullptr;
          const double v = std::strtod(s.c_str(), &end);
          if (s.empty() || end != s.c_str() + s.size()) fail("bad float literal '{}'", s);
          push(make_float(v));
          break;
        }
        case 'G': {
          need(8);
          uint64_t bits = 0;
          for (int i = 0; i < 8; ++i) bits = (bits << 8) | p_[pos_ + i];
          pos_ += 8;
          double v;
          std::memcpy(&v, &bits, 8);
          push(make_float(v));
          break;
        }
        case 'S': push(make_str(parse_string_repr(line()), NK::Str)); break;
        case 'T': {
          const int64_t len = static_cast<int32_t>(uint_le(4));
          if (len < 0) fail("negative BINSTRING length");
          push(make_str(take(static_cast<uint64_t>(len)), NK::Str));
          break;
        }
        case 'U': push(make_str(take(u8()), NK::Str)); break;
        case 'B': push(make_str(take(uint_le(4)), NK::Bytes)); break;
        case 'C': push(make_str(take(u8()), NK::Bytes)); break;
        case 0x8e: push(make_str(take(uint_le(8)), NK::Bytes)); break;  // BINBYTES8
        case 0x96: push(make_str(take(uint_le(8)), NK::Bytes)); break;  // BYTEARRAY8
        case 'V': push(make_str(parse_raw_unicode(line()), NK::Str)); break;
        case 'X': push(make_str(take(uint_le(4)), NK::Str)); break;
        case 0x8c: push(make_str(take(u8()), NK::Str)); break;
        case 0x8d: push(make_str(take(uint_le(8)), NK::Str)); break;
        case 0x97: {  // NEXT_BUFFER
          if (!opt_.buffers) fail("the pickle uses out-of-band buffers (NEXT_BUFFER) but none were given");
          if (next_buffer_ >= opt_.buffers->size())
            fail("NEXT_BUFFER: only {} out-of-band buffers were given", opt_.buffers->size());
          const auto& b = (*opt_.buffers)[next_buffer_++];
          push(make_str(std::string(b.begin(), b.end()), NK::Bytes));
          break;
        }
        case 0x98: top(); break;  // READONLY_BUFFER: no-op on the buffer at the top
        case ']': push(make(NK::List)); break;
        case ')': push(make(NK::Tuple)); break;
        case '}': push(make(NK::Dict)); break;
        case 0x8f: push(make(NK::List)); break;  // EMPTY_SET
        case 'l': push(make_seq(NK::List, pop_mark())); break;
        case 't': push(make_seq(NK::Tuple, pop_mark())); break;
        case 0x91: push(make_seq(NK::List, pop_mark())); break;  // FROZENSET
        case 0x85: {
          const NodeId a = pop();
          push(make_seq(NK::Tuple, {a}));
          break;
        }
        case 0x86: {
          const NodeId b = pop(), a = pop();
          push(make_seq(NK::Tuple, {a, b}));
          break;
        }
        case 0x87: {
          const NodeId c = pop(), b = pop(), a = pop();
          push(make_seq(NK::Tuple, {a, b, c}));
          break;
        }
        case 'a': {
          const NodeId v = pop();
          const NodeId l = top();
          if (node(l).kind != NK::List) fail("APPEND to a {}", nk_name(node(l).kind));
          charge_slots(1, "a list item");
          node(l).items.push_back(v);
          break;
        }
        case 'e':
        case 0x90: {  // APPENDS, ADDITEMS
          const std::vector<NodeId> items = pop_mark();
          const NodeId l = top();
          if (node(l).kind != NK::List) fail("APPENDS to a {}", nk_name(node(l).kind));
          charge_slots(items.size(), "list items");
          node(l).items.insert(node(l).items.end(), items.begin(), items.end());
          break;
        }
        case 'd': {
          const std::vector<NodeId> items = pop_mark();
          if (items.size() % 2) fail("DICT with an odd number of items");
          const NodeId d = make(NK::Dict);
          charge_slots(items.size(), "a dict");
          node(d).items = items;
          push(d);
          break;
        }
        case 's': {
          const NodeId v = pop(), k = pop();
          dict_set(top(), k, v);
          break;
        }
        case 'u': {
          const std::vector<NodeId> items = pop_mark();
          if (items.size() % 2) fail("SETITEMS with an odd number of items");
          const NodeId d = top();
          for (size_t i = 0; i < items.size(); i += 2) dict_set(d, items[i], items[i + 1]);
          break;
        }
        case 'c': {
          const std::string module = line();
          const std::string name = line();
          push(global(module, name));
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          const NodeId nm = pop(), md = pop();
          if (node(nm).kind != NK::Str || node(md).kind != NK::Str) fail("STACK_GLOBAL needs two strings");
          const std::string module = node(md).s, name = node(nm).s;
          push(global(module, name));
          break;
        }
        case 'R': {
          const NodeId args = pop(), fn = pop();
          push(call(fn, args, false));
          break;
        }
        case 0x92:  // NEWOBJ_EX: drop the kwargs, then as NEWOBJ
          pop();
          [[fallthrough]];
        case 0x81: {  // NEWOBJ
          const NodeId args = pop(), cls = pop();
          push(call(cls, args, true));
          break;
        }
        case 'i': {  // INST
          const std::string module = line();
          const std::string name = line();
          const NodeId cls = global(module, name);
          const NodeId args = make_seq(NK::Tuple, pop_mark());
          push(call(cls, args, false));
          break;
        }
        case 'o': {  // OBJ
          std::vector<NodeId> items = pop_mark();
          if (items.empty()) fail("OBJ without a class");
          const NodeId cls = items[0];
          items.erase(items.begin());
          push(call(cls, make_seq(NK::Tuple, std::move(items)), false));
          break;
        }
        case 'b': {  // BUILD
          const NodeId st = pop();
          const NodeId obj = top();
          Node& o = node(obj);
          if (o.kind == NK::Object) {
            if (o.state != kNone && node(o.state).kind == NK::Dict && node(st).kind == NK::Dict) {
              // state.update(st): a copy of st's items (st may be the state itself: a doubling).
              charge_slots(2 * node(st).items.size(), "BUILD state");
              const std::vector<NodeId> more = node(st).items;
              node(node(obj).state).items.insert(node(node(obj).state).items.end(), more.begin(), more.end());
            } else {
              o.state = st;
            }
          } else if (o.kind == NK::Dict && node(st).kind == NK::Dict) {
            // dict.update(st): copied, so DUP + BUILD on one dict doubles it (issue #22's input)
            charge_slots(2 * node(st).items.size(), "BUILD state");
            const std::vector<NodeId> more = node(st).items;
            node(obj).items.insert(node(obj).items.end(), more.begin(), more.end());
          } else if (o.kind == NK::List && node(st).kind == NK::None) {
          } else {
            fail("BUILD on a {}", nk_name(o.kind));
          }
          break;
        }
        case 'p': memo_put(static_cast<uint64_t>(parse_int_text(line()))); break;
        case 'q': memo_put(u8()); break;
        case 'r': memo_put(uint_le(4)); break;
        case 0x94: memo_put(memo_.size()); break;  // MEMOIZE
        case 'g': memo_get(static_cast<uint64_t>(parse_int_text(line()))); break;
        case 'h': memo_get(u8()); break;
        case 'j': memo_get(uint_le(4)); break;
        case 'P':
        case 'Q': fail("persistent IDs are not supported (is this a torch or joblib file?)");
        case 0x82:
        case 0x83:
        case 0x84: fail("extension-registry opcodes (EXT1/2/4) are not supported");
        default: fail("unknown opcode");
      }
    }
  }

  void memo_put(uint64_t key) {
    charge(kMemoEntryBytes, "a memo entry");
    memo_[key] = top();
  }
  void memo_get(uint64_t key) {
    const auto it = memo_.find(key);
    if (it == memo_.end()) fail("memo key {} is not defined", key);
    push(it->second);
  }

  // ---- conversion to PyValue --------------------------------------------------------------
  // Every allocation and copy of the reader is charged against kPickleBudget (read_budget.h)
  // before it is made; the charges only add up, so they bound the time as well.
  static constexpr int64_t kSlotBytes = 2 * sizeof(NodeId);  // a NodeId in a growing vector
  static constexpr int64_t kMemoEntryBytes = 64;             // an unordered_map node
  void charge(uint64_t bytes, const char* what) { meter_.charge(static_cast<uint64_t>(1), bytes, what); }
  void charge_slots(uint64_t n, const char* what) { meter_.charge(n, kSlotBytes, what); }
  [[noreturn]] void cfail(const std::string& what) const { SPA_THROW("{}: {}", name_, what); }

  const Node& cnode(NodeId id) const { return nodes_[id]; }

  PyValue convert(NodeId id, int depth) {
    if (depth > 200) cfail("nesting deeper than 200 levels (or a self-referencing structure)");
    const Node& x = cnode(id);
    // The decoded tree holds values, so a reference shared in the pickle is copied (and
    // charged) once per occurrence.
    charge(sizeof(PyValue) + x.s.size(), "the decoded value");
    switch (x.kind) {
      case NK::None: return PyValue();
      case NK::Bool: return PyValue(x.i != 0);
      case NK::Int: return PyValue(static_cast<int64_t>(x.i));
      case NK::Float: return PyValue(x.f);
      case NK::Str: return PyValue(x.s);
      case NK::Bytes: return PyValue::make_bytes(x.s);
      case NK::List:
      case NK::Tuple: {
        PyValue::List items;
        items.reserve(x.items.size());
        for (NodeId e : x.items) items.push_back(convert(e, depth + 1));
        return x.kind == NK::List ? PyValue::make_list(std::move(items)) : PyValue::make_tuple(std::move(items));
      }
      case NK::Dict: {
        PyValue::Dict d;
        std::unordered_map<std::string, size_t> index;  // Python semantics: a repeated key replaces
        for (size_t i = 0; i + 1 < x.items.size(); i += 2) {
          PyValue k = convert(x.items[i], depth + 1);
          PyValue v = convert(x.items[i + 1], depth + 1);
          std::string tag;
          if (k.kind() == PyValue::Kind::Str || k.kind() == PyValue::Kind::Bytes) tag = "s" + k.as_str();
          else if (k.kind() == PyValue::Kind::Int || k.kind() == PyValue::Kind::Bool) tag = "i" + std::to_string(k.as_int());
          if (!tag.empty()) {
            charge(tag.size() + kMemoEntryBytes, "the decoded dict's key index");
            const auto it = index.find(tag);
            if (it != index.end()) {
              d[it->second].second = std::move(v);
              continue;
            }
            index.emplace(tag, d.size());
          }
          d.emplace_back(std::move(k), std::move(v));
        }
        return PyValue::make_dict(std::move(d));
      }
      case NK::Global:
        cfail("the global '" + x.s + "' appears as a value; classes and functions cannot be loaded");
      case NK::Object: return convert_object(id, depth);
    }
    cfail("internal: unknown node");
  }

  std::vector<NodeId> tuple_items(NodeId id, const std::string& what) {
    if (id == kNone) cfail(what + " is missing");
    const Node& x = cnode(id);
    if (x.kind != NK::Tuple && x.kind != NK::List) cfail(what + " must be a tuple, got a " + nk_name(x.kind));
    charge_slots(x.items.size(), "a tuple copy");
    return x.items;
  }

  std::vector<int64_t> shape_of(NodeId id, const std::string& what) {
    std::vector<int64_t> shape;
    const Node& x = cnode(id);
    if (x.kind == NK::Int) return {x.i};
    for (NodeId e : tuple_items(id, what)) {
      const Node& d = cnode(e);
      if (d.kind != NK::Int || d.i < 0) cfail(what + " must hold non-negative ints");
      shape.push_back(d.i);
    }
    if (shape.size() > 32) cfail(what + " has more than 32 dimensions");
    return shape;
  }

  // numpy.dtype(typestr, align, copy) with BUILD state (version, byteorder, ...) -> "<f8".
  std::string dtype_descr(NodeId id) {
    const Node& x = cnode(id);
    if (x.kind == NK::Str) return x.s;  // tolerate a plain descr string
    if (x.kind != NK::Object || cnode(x.callable).s != "numpy.dtype")
      cfail(std::string("expected a numpy.dtype, got a ") + (x.kind == NK::Object ? cnode(x.callable).s : nk_name(x.kind)));
    const auto args = tuple_items(x.args, "numpy.dtype arguments");
    if (args.empty() || (cnode(args[0]).kind != NK::Str && cnode(args[0]).kind != NK::Bytes))
      cfail("numpy.dtype arguments must start with the type string");
    const std::string type = cnode(args[0]).s;
    std::string order = type.size() >= 2 && type.back() == '1' ? "|" : "<";
    if (x.state != kNone) {
      const auto st = tuple_items(x.state, "numpy.dtype state");
      if (st.size() >= 2 && (cnode(st[1]).kind == NK::Str || cnode(st[1]).kind == NK::Bytes)) order = cnode(st[1]).s;
      if (st.size() >= 5 && cnode(st[3]).kind != NK::None)
        cfail("structured numpy dtypes (with fields) are not supported");
    }
    if (order == "=") order = "<";  // numpy writes '=' only for native order; all our hosts are little-endian
    if (type.empty() || type[0] == '<' || type[0] == '>' || type[0] == '|') return type;
    if (type == "O8" || type == "O4" || type == "O") return "|O";
    return order + type;
  }

  NpyArray make_array(const std::string& descr, std::vector<int64_t> shape, bool fortran, NodeId data,
                      const std::string& what) {
    const DtypeInfo d = dtype_info(descr);
    if (d.valid && d.kind == 'O') cfail(what + ": object arrays (dtype=object) are not supported");
    if (!d.valid)
      cfail(what + ": unsupported dtype '" + descr + "' (expected one of f4 f8 i1 i2 i4 i8 u1 u2 u4 u8 b1)");
    check_npy_shape(shape, d.size, name_ + ": " + what);
    const Node& x = cnode(data);
    if (x.kind != NK::Bytes && x.kind != NK::Str)
      cfail(what + ": array data must be bytes, got a " + nk_name(x.kind));
    uint64_t need = d.size;
    for (int64_t dim : shape)
      if (dim == 0) need = 0;
    for (int64_t dim : shape) {
      if (need == 0) break;
      if (static_cast<uint64_t>(dim) > x.s.size() / need) need = std::numeric_limits<uint64_t>::max();
      else need *= static_cast<uint64_t>(dim);
    }
    if (need != x.s.size())
      cfail(fmt::format("{}: dtype '{}' shape {} needs {} bytes, the pickle holds {}", what, descr,
                        npy_shape_str(shape), need == std::numeric_limits<uint64_t>::max() ? std::string("too many")
                                                                                            : std::to_string(need),
                        x.s.size()));
    charge(x.s.size(), "array data");
    NpyArray a;
    a.descr = descr;
    a.shape = std::move(shape);
    a.fortran_order = fortran && a.shape.size() > 1;
    a.data.assign(x.s.begin(), x.s.end());
    return a;
  }

  // A state dict (or (dict, slots) tuple) as key -> node.
  std::vector<std::pair<std::string, NodeId>> state_dict(NodeId st) {
    std::vector<std::pair<std::string, NodeId>> out;
    if (st == kNone) return out;
    std::vector<NodeId> parts;
    if (cnode(st).kind == NK::Tuple) parts = tuple_items(st, "object state");
    else parts = {st};
    for (NodeId p : parts) {
      if (cnode(p).kind == NK::None) continue;
      if (cnode(p).kind != NK::Dict) cfail(std::string("object state must be a dict, got a ") + nk_name(cnode(p).kind));
      const auto& it = cnode(p).items;
      meter_.charge(static_cast<uint64_t>(it.size() / 2), sizeof(std::pair<std::string, NodeId>) * 2,
                    "an object's state");
      for (size_t i = 0; i + 1 < it.size(); i += 2)
        if (cnode(it[i]).kind == NK::Str || cnode(it[i]).kind == NK::Bytes) out.emplace_back(cnode(it[i]).s, it[i + 1]);
    }
    return out;
  }
  static NodeId lookup(const std::vector<std::pair<std::string, NodeId>>& d, const std::string& key) {
    NodeId found = kNone;
    for (const auto& [k, v] : d)
      if (k == key) found = v;  // last wins
    return found;
  }
  static std::string key_list(const std::vector<std::pair<std::string, NodeId>>& d) {
    std::string s;
    for (const auto& kv : d) s += (s.empty() ? "" : ", ") + kv.first;
    return s.empty() ? "none" : s;
  }

  PyValue convert_object(NodeId id, int depth) {
    const Node& x = cnode(id);
    const std::string g = cnode(x.callable).s;
    if (g == "numpy.core.multiarray._reconstruct") {
      if (x.state == kNone) cfail("numpy array without state (BUILD missing)");
      auto st = tuple_items(x.state, "numpy array state");
      if (st.size() == 5) st.erase(st.begin());  // (version, shape, dtype, fortran, data)
      if (st.size() != 4) cfail("numpy array state must have 4 or 5 items, has " + std::to_string(st.size()));
      const std::string descr = dtype_descr(st[1]);
      const Node& f = cnode(st[2]);
      if (f.kind != NK::Bool && f.kind != NK::Int) cfail("numpy array state: is_fortran must be a bool");
      return PyValue(make_array(descr, shape_of(st[0], "numpy array shape"), f.i != 0, st[3], "numpy array"));
    }
    if (g == "numpy.core.numeric._frombuffer") {
      const auto args = tuple_items(x.args, "_frombuffer arguments");
      if (args.size() != 4) cfail("numpy _frombuffer expects (buffer, dtype, shape, order)");
      const Node& order = cnode(args[3]);
      if (order.kind != NK::Str) cfail("numpy _frombuffer: order must be 'C' or 'F'");
      return PyValue(make_array(dtype_descr(args[1]), shape_of(args[2], "_frombuffer shape"), order.s == "F",
                                args[0], "numpy array (protocol 5 buffer)"));
    }
    if (g == "numpy.core.multiarray.scalar") {
      const auto args = tuple_items(x.args, "numpy scalar arguments");
      if (args.size() != 2) cfail("numpy scalar expects (dtype, data)");
      const std::string descr = dtype_descr(args[0]);
      if (descr == "|O") return convert(args[1], depth + 1);  // object scalar: the object itself
      return PyValue(make_array(descr, {}, false, args[1], "numpy scalar"));
    }
    if (g == "numpy.dtype") return PyValue(dtype_descr(id));
    if (starts_with(g, "scipy.sparse")) return PyValue(sparse_to_dense(x, g, depth));
    if (starts_with(g, "chumpy")) {
      const auto st = state_dict(x.state);
      for (const char* key : {"x", "_x", "a"}) {
        const NodeId v = lookup(st, key);
        if (v == kNone) continue;
        PyValue a = convert(v, depth + 1);
        if (a.kind() == PyValue::Kind::Array) return a;
      }
      cfail("chumpy object " + g + ": cannot recover its array (no numpy array under 'x' in its state; keys: " +
            key_list(st) + "); re-save the file with plain numpy arrays");
    }
    cfail("cannot represent an instance of " + g);
  }

  NpyArray state_array(const std::vector<std::pair<std::string, NodeId>>& st, const std::string& key,
                       const std::string& g, int depth) {
    const NodeId v = lookup(st, key);
    if (v == kNone) cfail(g + ": state lacks '" + key + "' (keys: " + key_list(st) + ")");
    PyValue a = convert(v, depth + 1);
    if (a.kind() != PyValue::Kind::Array) cfail(g + ": '" + key + "' is a " + a.kind_name() + ", expected an array");
    const NpyArray& arr = a.as_array();
    charge(arr.data.size() + static_cast<uint64_t>(arr.numel()) * 8, "a sparse matrix's arrays");  // + to_vector
    return arr;
  }

  NpyArray sparse_to_dense(const Node& x, const std::string& g, int depth) {
    const auto st = state_dict(x.state);
    NodeId sh = lookup(st, "_shape");
    if (sh == kNone) sh = lookup(st, "shape");
    if (sh == kNone) cfail(g + ": state lacks '_shape' (keys: " + key_list(st) + ")");
    const std::vector<int64_t> shape = shape_of(sh, g + " shape");
    if (shape.size() != 2) cfail(g + ": shape must have 2 dimensions");
    const int64_t rows = shape[0], cols = shape[1];
    if (rows > 0 && cols > (int64_t(1) << 40) / rows) cfail(g + ": dense size " + npy_shape_str(shape) + " too large");
    charge(static_cast<uint64_t>(rows * cols * 8), "a dense copy of a sparse matrix");
    const NpyArray data_a = state_array(st, "data", g, depth);
    const std::vector<double> data = data_a.to_vector<double>();
    std::vector<double> dense(static_cast<size_t>(rows * cols), 0.0);
    const bool is_coo = g.find("coo_") != std::string::npos;
    const bool is_csc = g.find("csc_") != std::string::npos;
    if (is_coo) {
      const auto r = state_array(st, "row", g, depth).to_vector<int64_t>();
      const auto c = state_array(st, "col", g, depth).to_vector<int64_t>();
      if (r.size() != data.size() || c.size() != data.size()) cfail(g + ": row/col/data lengths differ");
      for (size_t k = 0; k < data.size(); ++k) {
        if (r[k] < 0 || r[k] >= rows || c[k] < 0 || c[k] >= cols) cfail(g + ": index out of range");
        dense[static_cast<size_t>(r[k] * cols + c[k])] += data[k];
      }
    } else {
      const auto indices = state_array(st, "indices", g, depth).to_vector<int64_t>();
      const auto indptr = state_array(st, "indptr", g, depth).to_vector<int64_t>();
      const int64_t major = is_csc ? cols : rows, minor = is_csc ? rows : cols;
      if (static_cast<int64_t>(indptr.size()) != major + 1)
        cfail(fmt::format("{}: indptr has {} entries, expected {}", g, indptr.size(), major + 1));
      if (indices.size() != data.size()) cfail(g + ": indices and data lengths differ");
      for (int64_t j = 0; j < major; ++j) {
        const int64_t a = indptr[j], b = indptr[j + 1];
        if (a < 0 || b < a || b > static_cast<int64_t>(data.size())) cfail(g + ": indptr is not monotone or out of range");
        for (int64_t k = a; k < b; ++k) {
          const int64_t i = indices[k];
          if (i < 0 || i >= minor) cfail(g + ": index out of range");
          const int64_t r = is_csc ? i : j, c = is_csc ? j : i;
          dense[static_cast<size_t>(r * cols + c)] += data[k];
        }
      }
    }
    if (data_a.kind() == 'f' && data_a.item_size() == 4) {
      std::vector<float> f(dense.begin(), dense.end());
      return make_npy(shape, f.data());
    }
    return make_npy(shape, dense.data());
  }

  const uint8_t* p_;
  size_t n_;
  size_t pos_ = 0, op_pos_ = 0;
  int op_ = 0;
  std::string name_;
  PickleReadOptions opt_;
  std::deque<Node> nodes_;  // stable addresses, no reallocation peaks
  std::vector<NodeId> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, NodeId> memo_;
  size_t next_buffer_ = 0;
  ReadMeter meter_;
};

// ------------------------------------------------------------------------------------------
// Writer (protocol 2).

class Writer {
 public:
  std::vector<uint8_t> out;

  void run(const PyValue& v) {
    out.push_back(0x80);
    out.push_back(2);
    value(v, 0);
    out.push_back('.');
  }

 private:
  void op(uint8_t c) { out.push_back(c); }
  void raw(const std::string& s) { out.insert(out.end(), s.begin(), s.end()); }
  void le(uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out.push_back(static_cast<uint8_t>((v >> (8 * i)) & 0xff));
  }
  void global(const char* module, const char* name) {
    op('c');
    raw(module);
    op('\n');
    raw(name);
    op('\n');
  }
  void unicode(const std::string& s) {
    op('X');
    le(s.size(), 4);
    raw(s);
  }
  void integer(int64_t v) {
    if (v >= 0 && v < 256) {
      op('K');
      le(static_cast<uint64_t>(v), 1);
    } else if (v >= 0 && v < 65536) {
      op('M');
      le(static_cast<uint64_t>(v), 2);
    } else if (v >= std::numeric_limits<int32_t>::min() && v <= std::numeric_limits<int32_t>::max()) {
      op('J');
      le(static_cast<uint64_t>(static_cast<uint32_t>(static_cast<int32_t>(v))), 4);
    } else {
      op(0x8a);
      op(8);
      le(static_cast<uint64_t>(v), 8);
    }
  }
  // Python 3 writes bytes at protocol 2 as _codecs.encode(latin1_text, 'latin1').
  void bytes(const std::string& b) {
    global("_codecs", "encode");
    unicode(latin1_to_utf8(b));
    unicode("latin1");
    op(0x86);  // TUPLE2
    op('R');
  }
  void dtype(const NpyArray& a) {
    const DtypeInfo d = dtype_info(a.descr);
    const char order = a.descr[0] == '>' ? '>' : (d.size == 1 ? '|' : '<');
    global("numpy", "dtype");
    unicode(std::string(1, d.kind) + std::to_string(d.size));
    op(0x89);  // align False
    op(0x88);  // copy True
    op(0x87);  // TUPLE3
    op('R');
    op('(');
    integer(3);
    unicode(std::string(1, order));
    op('N');
    op('N');
    op('N');
    integer(-1);
    integer(-1);
    integer(0);
    op('t');
    op('b');
  }
  void array(const NpyArray& a) {
    check_npy_dtype(a.descr, "write_pickle");
    const uint64_t need = static_cast<uint64_t>(a.numel()) * a.item_size();
    SPA_CHECK(need == a.data.size(), "write_pickle: array of dtype '{}' shape {} holds {} bytes, expected {}", a.descr,
              a.shape_str(), a.data.size(), need);
    global("numpy.core.multiarray", "_reconstruct");
    global("numpy", "ndarray");
    integer(0);
    op(0x85);  // TUPLE1
    bytes("b");
    op(0x87);
    op('R');
    op('(');
    integer(1);
    op('(');
    for (int64_t d : a.shape) integer(d);
    op('t');
    dtype(a);
    op(a.fortran_order ? 0x88 : 0x89);
    bytes(std::string(a.data.begin(), a.data.end()));
    op('t');
    op('b');
  }
  void value(const PyValue& v, int depth) {
    SPA_CHECK(depth <= 200, "write_pickle: nesting deeper than 200 levels");
    using K = PyValue::Kind;
    switch (v.kind()) {
      case K::None: op('N'); break;
      case K::Bool: op(v.as_bool() ? 0x88 : 0x89); break;
      case K::Int: integer(v.as_int()); break;
      case K::Float: {
        op('G');
        uint64_t bits;
        const double f = v.as_float();
        std::memcpy(&bits, &f, 8);
        for (int i = 7; i >= 0; --i) out.push_back(static_cast<uint8_t>((bits >> (8 * i)) & 0xff));
        break;
      }
      case K::Str: unicode(v.as_str()); break;
      case K::Bytes: bytes(v.as_str()); break;
      case K::List:
        op(']');
        if (!v.list().empty()) {
          op('(');
          for (const auto& e : v.list()) value(e, depth + 1);
          op('e');
        }
        break;
      case K::Tuple:
        op('(');
        for (const auto& e : v.list()) value(e, depth + 1);
        op('t');
        break;
      case K::Dict:
        op('}');
        if (!v.dict().empty()) {
          op('(');
          for (const auto& [k, e] : v.dict()) {
            value(k, depth + 1);
            value(e, depth + 1);
          }
          op('u');
        }
        break;
      case K::Array: array(v.as_array()); break;
    }
  }
};

}  // namespace

PyValue parse_pickle(const uint8_t* bytes, size_t size, const std::string& name, const PickleReadOptions& options) {
  return Vm(bytes, size, name, options).run();
}
PyValue parse_pickle(const std::vector<uint8_t>& bytes, const std::string& name, const PickleReadOptions& options) {
  return parse_pickle(bytes.data(), bytes.size(), name, options);
}
PyValue read_pickle(const fs::path& path, const PickleReadOptions& options) {
  return parse_pickle(read_file_bytes(path), path.string(), options);
}

std::vector<uint8_t> serialize_pickle(const PyValue& value) {
  Writer w;
  w.run(value);
  return std::move(w.out);
}
void write_pickle(const fs::path& path, const PyValue& value) {
  const auto bytes = serialize_pickle(value);
  write_bytes_atomic(path, bytes.data(), bytes.size());
}

}  // namespace spa::io
