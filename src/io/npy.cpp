#include "spa/io/npy.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "npy_header.h"

namespace spa::io {


namespace {

constexpr uint8_t kMagic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};

bool host_little_endian() {
  const uint16_t x = 1;
  uint8_t b;
  std::memcpy(&b, &x, 1);
  return b == 1;
}

// A tiny parser for the Python dict literal numpy writes as the header, e.g.
// {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }
class HeaderParser {
 public:
  HeaderParser(const std::string& s, const std::string& name) : s_(s), name_(name) {}

  NpyHeader parse() {
    NpyHeader h;
    bool have_descr = false, have_order = false, have_shape = false;
    skip_ws();
    expect('{');
    while (true) {
      skip_ws();
      if (peek() == '}') break;
      const std::string key = parse_string();
      skip_ws();
      expect(':');
      skip_ws();
      if (key == "descr") {
        if (peek() != '\'' && peek() != '"')
          fail("'descr' is not a simple dtype string (structured dtypes are not supported)");
        h.descr = parse_string();
        have_descr = true;
      } else if (key == "fortran_order") {
        h.fortran_order = parse_bool();
        have_order = true;
      } else if (key == "shape") {
        h.shape = parse_shape();
        have_shape = true;
      } else {
        fail("unexpected key '" + key + "'");
      }
      skip_ws();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      skip_ws();
      if (peek() != '}') fail("expected ',' or '}'");
    }
    if (!have_descr || !have_order || !have_shape)
      fail("header must contain 'descr', 'fortran_order' and 'shape'");
    return h;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    SPA_THROW("{}: malformed .npy header at character {}: {} (header: {})", name_, pos_, what,
              s_.substr(0, 200));
  }
  char peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }
  void skip_ws() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
      ++pos_;
  }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++pos_;
  }
  std::string parse_string() {
    const char q = peek();
    if (q != '\'' && q != '"') fail("expected a quoted string");
    ++pos_;
    std::string out;
    while (pos_ < s_.size() && s_[pos_] != q) {
      if (s_[pos_] == '\\') fail("escapes in header strings are not supported");
      out += s_[pos_++];
    }
    expect(q);
    return out;
  }
  bool parse_bool() {
    if (s_.compare(pos_, 4, "True") == 0) {
      pos_ += 4;
      return true;
    }
    if (s_.compare(pos_, 5, "False") == 0) {
      pos_ += 5;
      return false;
    }
    fail("expected True or False");
  }
  std::vector<int64_t> parse_shape() {
    std::vector<int64_t> shape;
    expect('(');
    while (true) {
      skip_ws();
      if (peek() == ')') break;
      if (peek() < '0' || peek() > '9') fail("expected a non-negative integer dimension");
      int64_t v = 0;
      while (peek() >= '0' && peek() <= '9') {
        if (v > (std::numeric_limits<int64_t>::max() - 9) / 10) fail("dimension too large");
        v = v * 10 + (peek() - '0');
        ++pos_;
      }
      if (peek() == 'L') ++pos_;  // Python 2 long literal
      shape.push_back(v);
      skip_ws();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      skip_ws();
      if (peek() != ')') fail("expected ',' or ')' in shape");
    }
    expect(')');
    if (shape.size() > 32) fail("more than 32 dimensions");
    return shape;
  }

  const std::string& s_;
  const std::string& name_;
  size_t pos_ = 0;
};

template <class S>
S load_elem(const uint8_t* p, bool swap) {
  uint8_t b[sizeof(S)];
  std::memcpy(b, p, sizeof(S));
  if (swap)
    for (size_t i = 0; i < sizeof(S) / 2; ++i) std::swap(b[i], b[sizeof(S) - 1 - i]);
  S v;
  std::memcpy(&v, b, sizeof(S));
  return v;
}

template <class T, class S>
T cast_elem(S v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v != S(0);
  } else {
    return static_cast<T>(v);
  }
}

// Calls f(dst_index, src_byte_offset) for every element in C order.
template <class F>
void for_each_c_order(const NpyArray& a, F&& f) {
  const int64_t n = a.numel();
  if (n == 0) return;
  const size_t isz = a.item_size();
  if (!a.fortran_order || a.shape.size() < 2) {
    for (int64_t i = 0; i < n; ++i) f(i, static_cast<size_t>(i) * isz);
    return;
  }
  const size_t nd = a.shape.size();
  std::vector<int64_t> fstride(nd), idx(nd, 0);
  int64_t s = 1;
  for (size_t k = 0; k < nd; ++k) {
    fstride[k] = s;
    s *= a.shape[k];
  }
  int64_t off = 0;
  for (int64_t i = 0; i < n; ++i) {
    f(i, static_cast<size_t>(off) * isz);
    // Increment the C-order multi-index (last axis fastest), keeping the Fortran offset in step.
    for (size_t k = nd; k-- > 0;) {
      if (++idx[k] < a.shape[k]) {
        off += fstride[k];
        break;
      }
      off -= fstride[k] * (a.shape[k] - 1);
      idx[k] = 0;
    }
  }
}

template <class T, class S>
void convert_all(const NpyArray& a, std::vector<T>& out, bool swap) {
  const uint8_t* base = a.data.data();
  for_each_c_order(a, [&](int64_t i, size_t off) { out[i] = cast_elem<T>(load_elem<S>(base + off, swap)); });
}

template <class T>
const char* descr_of();
template <> const char* descr_of<float>() { return "<f4"; }
template <> const char* descr_of<double>() { return "<f8"; }
template <> const char* descr_of<int8_t>() { return "|i1"; }
template <> const char* descr_of<int16_t>() { return "<i2"; }
template <> const char* descr_of<int32_t>() { return "<i4"; }
template <> const char* descr_of<int64_t>() { return "<i8"; }
template <> const char* descr_of<uint8_t>() { return "|u1"; }
template <> const char* descr_of<uint16_t>() { return "<u2"; }
template <> const char* descr_of<uint32_t>() { return "<u4"; }
template <> const char* descr_of<uint64_t>() { return "<u8"; }
template <> const char* descr_of<bool>() { return "|b1"; }

}  // namespace

DtypeInfo dtype_info(const std::string& descr) {
  DtypeInfo d;
  if (descr.size() < 2) return d;
  size_t p = 0;
  char order = '=';
  if (descr[0] == '<' || descr[0] == '>' || descr[0] == '|' || descr[0] == '=') {
    order = descr[0];
    p = 1;
  }
  if (p >= descr.size()) return d;
  d.kind = descr[p];
  const std::string sz = descr.substr(p + 1);
  // '=' is native; '|' (not applicable) never swaps.
  const bool native_le = host_little_endian();
  const bool le = order == '<' || ((order == '=' || order == '|') && native_le);
  if (d.kind == 'O') {
    d.valid = (sz.empty() || sz == "8" || sz == "4");
    d.size = 8;
    return d;
  }
  if (d.kind == 'U' || d.kind == 'S') {  // fixed-width text: UCS-4 code points or bytes per element
    if (sz.empty() || sz.size() > 9 || sz.find_first_not_of("0123456789") != std::string::npos) return d;
    const size_t chars = std::stoul(sz);
    d.size = chars * (d.kind == 'U' ? 4 : 1);
    d.valid = chars > 0;
    d.swap = d.kind == 'U' && le != native_le;
    return d;
  }
  if (sz != "1" && sz != "2" && sz != "4" && sz != "8") return d;
  d.size = static_cast<size_t>(sz[0] - '0');
  d.swap = d.size > 1 && (le != native_le);
  if (order == '|' && d.size > 1) return d;  // '|' (not applicable) only for one-byte types
  if (d.kind == 'f') d.valid = d.size == 4 || d.size == 8;
  else if (d.kind == 'i' || d.kind == 'u') d.valid = true;
  else if (d.kind == 'b') d.valid = d.size == 1;
  return d;
}

void check_npy_dtype(const std::string& descr, const std::string& name) {
  const DtypeInfo d = dtype_info(descr);
  SPA_CHECK(d.valid && d.numeric(), "{}: unsupported dtype '{}' (expected one of f4 f8 i1 i2 i4 i8 u1 u2 u4 u8 b1)",
            name, descr);
}

int64_t NpyArray::numel() const {
  for (int64_t d : shape)
    if (d == 0) return 0;
  int64_t n = 1;
  for (int64_t d : shape) {
    SPA_CHECK(d > 0 && n <= std::numeric_limits<int64_t>::max() / d, "array shape {} has a negative dimension or "
              "more than 2^63 elements", shape_str());
    n *= d;
  }
  return n;
}

void check_npy_shape(const std::vector<int64_t>& shape, size_t item_size, const std::string& name) {
  int64_t n = static_cast<int64_t>(std::max<size_t>(item_size, 1));
  for (int64_t d : shape) {
    SPA_CHECK(d >= 0, "{}: negative dimension in shape {}", name, npy_shape_str(shape));
    if (d == 0) continue;
    SPA_CHECK(n <= std::numeric_limits<int64_t>::max() / d,
              "{}: array is too big: shape {} with {}-byte elements overflows 2^63 bytes (numpy rejects it too)",
              name, npy_shape_str(shape), item_size);
    n *= d;
  }
}
size_t NpyArray::item_size() const { return dtype_info(descr).size; }

std::vector<std::string> NpyArray::to_strings() const {
  const DtypeInfo d = dtype_info(descr);
  SPA_CHECK(d.valid && (d.kind == 'U' || d.kind == 'S'), "cannot read an array of dtype '{}' (shape {}) as text",
            descr, shape_str());
  std::vector<std::string> out;
  const int64_t n = numel();
  out.reserve(static_cast<size_t>(n));
  // Fortran order does not matter for 0-d and 1-d arrays (the only text arrays data sets carry);
  // higher ranks come back in storage order.
  for (int64_t i = 0; i < n; ++i) {
    const uint8_t* e = data.data() + static_cast<size_t>(i) * d.size;
    std::string t;
    if (d.kind == 'S') {
      t.assign(reinterpret_cast<const char*>(e), d.size);
    } else {
      for (size_t c = 0; c < d.size / 4; ++c) {  // UCS-4 -> UTF-8
        uint32_t cp;
        std::memcpy(&cp, e + 4 * c, 4);
        if (d.swap) cp = __builtin_bswap32(cp);
        if (cp < 0x80) t += static_cast<char>(cp);
        else if (cp < 0x800) t += static_cast<char>(0xC0 | (cp >> 6)), t += static_cast<char>(0x80 | (cp & 0x3F));
        else if (cp < 0x10000)
          t += static_cast<char>(0xE0 | (cp >> 12)), t += static_cast<char>(0x80 | ((cp >> 6) & 0x3F)),
              t += static_cast<char>(0x80 | (cp & 0x3F));
        else
          t += static_cast<char>(0xF0 | (cp >> 18)), t += static_cast<char>(0x80 | ((cp >> 12) & 0x3F)),
              t += static_cast<char>(0x80 | ((cp >> 6) & 0x3F)), t += static_cast<char>(0x80 | (cp & 0x3F));
      }
    }
    t.erase(t.find_last_not_of('\0') + 1);  // numpy pads with NULs
    out.push_back(std::move(t));
  }
  return out;
}
char NpyArray::kind() const { return dtype_info(descr).kind; }

std::string NpyArray::shape_str() const { return npy_shape_str(shape); }

std::string npy_shape_str(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

template <class T>
std::vector<T> NpyArray::to_vector() const {
  const DtypeInfo d = dtype_info(descr);
  SPA_CHECK(d.valid && d.numeric(), "cannot convert an array of dtype '{}' (shape {}) to numbers", descr,
            shape_str());
  const int64_t n = numel();
  SPA_CHECK(static_cast<uint64_t>(n) * d.size == data.size(),
            "array of dtype '{}' and shape {} holds {} bytes, expected {}", descr, shape_str(), data.size(),
            static_cast<uint64_t>(n) * d.size);
  std::vector<T> out(static_cast<size_t>(n));
  const bool s = d.swap;
  switch (d.kind) {
    case 'f':
      if (d.size == 4) convert_all<T, float>(*this, out, s);
      else convert_all<T, double>(*this, out, s);
      break;
    case 'i':
      if (d.size == 1) convert_all<T, int8_t>(*this, out, s);
      else if (d.size == 2) convert_all<T, int16_t>(*this, out, s);
      else if (d.size == 4) convert_all<T, int32_t>(*this, out, s);
      else convert_all<T, int64_t>(*this, out, s);
      break;
    case 'u':
      if (d.size == 1) convert_all<T, uint8_t>(*this, out, s);
      else if (d.size == 2) convert_all<T, uint16_t>(*this, out, s);
      else if (d.size == 4) convert_all<T, uint32_t>(*this, out, s);
      else convert_all<T, uint64_t>(*this, out, s);
      break;
    case 'b':
      convert_all<T, uint8_t>(*this, out, s);
      break;
    default:
      SPA_THROW("unsupported dtype '{}'", descr);
  }
  return out;
}

// std::vector<bool> has no contiguous storage; specialise via a byte vector.
template <>
std::vector<bool> NpyArray::to_vector<bool>() const {
  // Convert from the widest type (a uint8 intermediate would turn 256 into false).
  const DtypeInfo d = dtype_info(descr);
  std::vector<bool> out(static_cast<size_t>(numel()));
  if (d.kind == 'f') {
    const auto v = to_vector<double>();
    for (size_t i = 0; i < v.size(); ++i) out[i] = v[i] != 0.0;
  } else {
    const auto v = to_vector<uint64_t>();
    for (size_t i = 0; i < v.size(); ++i) out[i] = v[i] != 0;
  }
  return out;
}

template std::vector<float> NpyArray::to_vector<float>() const;
template std::vector<double> NpyArray::to_vector<double>() const;
template std::vector<int8_t> NpyArray::to_vector<int8_t>() const;
template std::vector<int16_t> NpyArray::to_vector<int16_t>() const;
template std::vector<int32_t> NpyArray::to_vector<int32_t>() const;
template std::vector<int64_t> NpyArray::to_vector<int64_t>() const;
template std::vector<uint8_t> NpyArray::to_vector<uint8_t>() const;
template std::vector<uint16_t> NpyArray::to_vector<uint16_t>() const;
template std::vector<uint32_t> NpyArray::to_vector<uint32_t>() const;
template std::vector<uint64_t> NpyArray::to_vector<uint64_t>() const;

template <class T>
NpyArray make_npy(const std::vector<int64_t>& shape, const T* data) {
  NpyArray a;
  a.descr = descr_of<T>();
  a.shape = shape;
  for (int64_t d : shape) SPA_CHECK(d >= 0, "make_npy: negative dimension in shape {}", npy_shape_str(shape));
  const int64_t n = a.numel();
  a.data.resize(static_cast<size_t>(n) * sizeof(T));
  if constexpr (std::is_same_v<T, bool>) {
    for (int64_t i = 0; i < n; ++i) a.data[i] = data[i] ? 1 : 0;
  } else {
    if (!host_little_endian()) {
      for (int64_t i = 0; i < n; ++i) {
        const T v = load_elem<T>(reinterpret_cast<const uint8_t*>(data + i), true);
        std::memcpy(a.data.data() + i * sizeof(T), &v, sizeof(T));
      }
    } else if (n > 0) {
      std::memcpy(a.data.data(), data, a.data.size());
    }
  }
  return a;
}

template NpyArray make_npy<float>(const std::vector<int64_t>&, const float*);
template NpyArray make_npy<double>(const std::vector<int64_t>&, const double*);
template NpyArray make_npy<int8_t>(const std::vector<int64_t>&, const int8_t*);
template NpyArray make_npy<int16_t>(const std::vector<int64_t>&, const int16_t*);
template NpyArray make_npy<int32_t>(const std::vector<int64_t>&, const int32_t*);
template NpyArray make_npy<int64_t>(const std::vector<int64_t>&, const int64_t*);
template NpyArray make_npy<uint8_t>(const std::vector<int64_t>&, const uint8_t*);
template NpyArray make_npy<uint16_t>(const std::vector<int64_t>&, const uint16_t*);
template NpyArray make_npy<uint32_t>(const std::vector<int64_t>&, const uint32_t*);
template NpyArray make_npy<uint64_t>(const std::vector<int64_t>&, const uint64_t*);
template NpyArray make_npy<bool>(const std::vector<int64_t>&, const bool*);

NpyHeader parse_npy_header(const uint8_t* bytes, size_t size, const std::string& name) {
  SPA_CHECK(size >= 10, "{}: not a .npy file: {} bytes, expected at least 10", name, size);
  SPA_CHECK(std::memcmp(bytes, kMagic, 6) == 0, "{}: not a .npy file (bad magic, expected \\x93NUMPY)", name);
  const int major = bytes[6], minor = bytes[7];
  size_t header_len = 0, pos = 0;
  if (major == 1) {
    header_len = bytes[8] | (size_t(bytes[9]) << 8);
    pos = 10;
  } else if (major == 2 || major == 3) {
    SPA_CHECK(size >= 12, "{}: truncated .npy header ({} bytes)", name, size);
    header_len = bytes[8] | (size_t(bytes[9]) << 8) | (size_t(bytes[10]) << 16) | (size_t(bytes[11]) << 24);
    pos = 12;
  } else {
    SPA_THROW("{}: unsupported .npy format version {}.{} (expected 1.0, 2.0 or 3.0)", name, major, minor);
  }
  SPA_CHECK(header_len <= size - pos, "{}: truncated .npy file: header needs {} bytes, only {} present", name,
            header_len, size - pos);
  const std::string header(reinterpret_cast<const char*>(bytes + pos), header_len);
  NpyHeader h = HeaderParser(header, name).parse();
  h.data_offset = pos + header_len;
  return h;
}

namespace {

// Everything parse_npy checks; the data bytes start at *data_offset and are not copied here.
NpyArray parse_npy_checked(const uint8_t* bytes, size_t size, const std::string& name, size_t* data_offset) {
  const NpyHeader h = parse_npy_header(bytes, size, name);
  *data_offset = h.data_offset;
  NpyArray a;
  a.descr = h.descr;
  a.shape = h.shape;
  a.fortran_order = h.fortran_order;
  const DtypeInfo d = dtype_info(h.descr);
  const size_t avail = size - h.data_offset;
  if (d.valid && d.kind == 'O') return a;  // pickled object payload: kept opaque (no code execution)
  SPA_CHECK(d.valid, "{}: unsupported dtype '{}' (expected one of f4 f8 i1 i2 i4 i8 u1 u2 u4 u8 b1, Un, Sn)",
            name, h.descr);
  check_npy_shape(h.shape, d.size, name);
  // Overflow-safe element count: every partial product must fit in the bytes present.
  uint64_t need = d.size;
  for (int64_t dim : h.shape)
    if (dim == 0) need = 0;
  for (int64_t dim : h.shape) {
    if (need == 0) break;
    SPA_CHECK(static_cast<uint64_t>(dim) <= avail / need,
              "{}: truncated .npy data: dtype '{}' shape {} needs more than the {} bytes present", name, h.descr,
              npy_shape_str(h.shape), avail);
    need *= static_cast<uint64_t>(dim);
  }
  SPA_CHECK(need == avail, "{}: .npy data size mismatch: dtype '{}' shape {} needs {} bytes, file has {}", name,
            h.descr, npy_shape_str(h.shape), need, avail);
  return a;
}

}  // namespace

NpyArray parse_npy(const uint8_t* bytes, size_t size, const std::string& name) {
  size_t offset = 0;
  NpyArray a = parse_npy_checked(bytes, size, name, &offset);
  a.data.assign(bytes + offset, bytes + size);
  return a;
}

NpyArray parse_npy_owned(ByteBuffer&& bytes, const std::string& name) {
  size_t offset = 0;
  NpyArray a = parse_npy_checked(bytes.data(), bytes.size(), name, &offset);
  bytes.erase(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(offset));  // in place
  a.data = std::move(bytes);
  return a;
}

NpyArray parse_npy(const std::vector<uint8_t>& bytes, const std::string& name) {
  return parse_npy(bytes.data(), bytes.size(), name);
}

std::vector<uint8_t> serialize_npy(const NpyArray& a) {
  check_npy_dtype(a.descr, "serialize_npy");
  for (int64_t d : a.shape) SPA_CHECK(d >= 0, "serialize_npy: negative dimension in shape {}", a.shape_str());
  const uint64_t need = static_cast<uint64_t>(a.numel()) * a.item_size();
  SPA_CHECK(need == a.data.size(), "serialize_npy: dtype '{}' shape {} needs {} bytes, array holds {}", a.descr,
            a.shape_str(), need, a.data.size());
  std::string header = "{'descr': '" + a.descr + "', 'fortran_order': " + (a.fortran_order ? "True" : "False") +
                       ", 'shape': " + a.shape_str() + ", }";
  // Pad with spaces so that the data starts on a 64-byte boundary (numpy >= 1.x does the same),
  // ending with a newline.
  auto padded_len = [&](size_t prefix) {
    const size_t total = prefix + header.size() + 1;
    return header.size() + 1 + (64 - total % 64) % 64;
  };
  int major = 1;
  size_t prefix = 10;
  size_t hlen = padded_len(prefix);
  if (hlen > 65535) {
    major = 2;
    prefix = 12;
    hlen = padded_len(prefix);
  }
  header.append(hlen - header.size() - 1, ' ');
  header += '\n';
  std::vector<uint8_t> out;
  out.reserve(prefix + hlen + a.data.size());
  out.insert(out.end(), kMagic, kMagic + 6);
  out.push_back(static_cast<uint8_t>(major));
  out.push_back(0);
  out.push_back(static_cast<uint8_t>(hlen & 0xff));
  out.push_back(static_cast<uint8_t>((hlen >> 8) & 0xff));
  if (major == 2) {
    out.push_back(static_cast<uint8_t>((hlen >> 16) & 0xff));
    out.push_back(static_cast<uint8_t>((hlen >> 24) & 0xff));
  }
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), a.data.begin(), a.data.end());
  return out;
}

NpyArray read_npy(const fs::path& path) { return parse_npy(read_file_bytes(path), path.string()); }

void write_npy(const fs::path& path, const NpyArray& a) {
  const auto bytes = serialize_npy(a);
  write_bytes_atomic(path, bytes.data(), bytes.size());
}

}  // namespace spa::io
