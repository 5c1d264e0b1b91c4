// .npy / .npz against numpy as the real producer and consumer, plus malformed inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/io/npy.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"
#include "test_util.h"

namespace spa::io {
namespace {

using test::run_python;
using test::TempDir;

// Values numpy writes for every dtype below (12 elements, shape (3, 4)).
const char* kMakeArrays = R"PY(
import numpy as np
def arrays():
    b = np.arange(12)
    out = {
        'f4': (b * 0.25 - 1.5).astype('<f4').reshape(3, 4),
        'f8': (b * 0.125 - 0.5).astype('<f8').reshape(3, 4),
        'i1': (b * 3 - 7).astype('i1').reshape(3, 4),
        'i2': (b * 300 - 700).astype('<i2').reshape(3, 4),
        'i4': (b * 3 - 7).astype('<i4').reshape(3, 4),
        'i8': (b + 2**40).astype('<i8').reshape(3, 4),
        'u1': (b * 20).astype('u1').reshape(3, 4),
        'u2': (b * 5000).astype('<u2').reshape(3, 4),
        'u4': (b + 2**31).astype('<u4').reshape(3, 4),
        'u8': (b.astype('u8') + np.uint64(2**63)).astype('<u8').reshape(3, 4),
        'b1': (b % 3 == 0).reshape(3, 4),
    }
    out['be_f4'] = out['f4'].astype('>f4')
    out['be_f8'] = out['f8'].astype('>f8')
    out['be_i4'] = out['i4'].astype('>i4')
    out['be_i8'] = out['i8'].astype('>i8')
    out['be_u4'] = out['u4'].astype('>u4')
    out['fortran'] = np.asfortranarray(np.arange(24, dtype='<f8').reshape(2, 3, 4))
    out['fortran_i4'] = np.asfortranarray(np.arange(24, dtype='<i4').reshape(4, 6))
    out['scalar'] = np.array(3.5, dtype='<f4')
    out['empty'] = np.zeros((0, 3), dtype='<f4')
    return out
)PY";

// The values above, computed independently, as doubles in C order.
std::vector<double> expected(const std::string& key) {
  std::vector<double> v;
  std::string k = key.rfind("be_", 0) == 0 ? key.substr(3) : key;
  for (int i = 0; i < 12; ++i) {
    if (k == "f4") v.push_back(i * 0.25 - 1.5);
    else if (k == "f8") v.push_back(i * 0.125 - 0.5);
    else if (k == "i1" || k == "i4") v.push_back(i * 3 - 7);
    else if (k == "i2") v.push_back(i * 300 - 700);
    else if (k == "i8") v.push_back(std::ldexp(1.0, 40) + i);
    else if (k == "u1") v.push_back(i * 20);
    else if (k == "u2") v.push_back(i * 5000);
    else if (k == "u4") v.push_back(std::ldexp(1.0, 31) + i);
    else if (k == "u8") v.push_back(std::ldexp(1.0, 63) + i);
    else if (k == "b1") v.push_back(i % 3 == 0);
  }
  if (k == "fortran") {
    v.clear();
    for (int i = 0; i < 24; ++i) v.push_back(i);
  }
  if (k == "fortran_i4") {
    v.clear();
    for (int i = 0; i < 24; ++i) v.push_back(i);
  }
  if (k == "scalar") v = {3.5};
  if (k == "empty") v.clear();
  return v;
}

std::vector<int64_t> expected_shape(const std::string& key) {
  if (key == "fortran") return {2, 3, 4};
  if (key == "fortran_i4") return {4, 6};
  if (key == "scalar") return {};
  if (key == "empty") return {0, 3};
  return {3, 4};
}

void check_array(const std::string& key, const NpyArray& a) {
  SCOPED_TRACE(key + " descr " + a.descr);
  EXPECT_EQ(a.shape, expected_shape(key));
  const auto got = a.to_vector<double>();
  const auto want = expected(key);
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], want[i]) << "element " << i;
  if (key == "i8" || key == "be_i8") EXPECT_EQ(a.to_vector<int64_t>()[11], (int64_t(1) << 40) + 11);
  if (key == "u8") EXPECT_EQ(a.to_vector<uint64_t>()[5], (uint64_t(1) << 63) + 5);
  if (key == "b1") {
    const auto b = a.to_vector<bool>();
    EXPECT_TRUE(b[0] && b[3] && !b[1]);
  }
  if (key.rfind("fortran", 0) == 0) EXPECT_TRUE(a.fortran_order);
}

std::string python_or_fail(const std::string& script, const std::vector<std::string>& args) {
  std::string out;
  const int rc = run_python(script, args, &out);
  EXPECT_EQ(rc, 0) << "python failed:\n" << out;
  return out;
}

TEST(Npy, ReadsEveryDtypeNumpyWrites) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("npy");
  python_or_fail(std::string(kMakeArrays) + R"PY(
import sys, os
for k, a in arrays().items():
    np.save(os.path.join(sys.argv[1], k + '.npy'), a)
)PY",
                 {dir.path().string()});
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    const std::string key = e.path().stem().string();
    check_array(key, read_npy(e.path()));
    ++n;
  }
  EXPECT_EQ(n, 20);
}

TEST(Npy, HeaderVersions2And3) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("npyv");
  python_or_fail(R"PY(
import sys, os, numpy as np
a = np.arange(12, dtype='<f4').reshape(3, 4)
for v in [(1, 0), (2, 0), (3, 0)]:
    with open(os.path.join(sys.argv[1], 'v%d.npy' % v[0]), 'wb') as f:
        np.lib.format.write_array(f, a, version=v)
)PY",
                 {dir.path().string()});
  for (int v = 1; v <= 3; ++v) {
    const auto path = dir / ("v" + std::to_string(v) + ".npy");
    EXPECT_EQ(read_file_bytes(path)[6], v);
    const NpyArray a = read_npy(path);
    EXPECT_EQ(a.shape, (std::vector<int64_t>{3, 4}));
    EXPECT_EQ(a.to_vector<float>()[7], 7.f);
  }
}

// fuzz_npy found it: a zero dimension made the byte count 0, and numel() then overflowed int64
// on the other dimensions (UB). numpy rejects such a shape ("array is too big"), so do we.
TEST(Npy, ZeroDimensionDoesNotExcuseAnOverflowingShape) {
  std::string header = "{'descr': '<i2', 'fortran_order': False, 'shape': (143, 444444444443, 4, 4444, 44444, 0), }";
  header.resize(118, ' ');
  header += '\n';
  std::vector<uint8_t> bytes = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, static_cast<uint8_t>(header.size()), 0};
  bytes.insert(bytes.end(), header.begin(), header.end());
  try {
    parse_npy(bytes, "zero.npy");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("zero.npy: array is too big"), std::string::npos) << e.what();
  }
  // A zero-size array with sane dimensions is still fine, and so is its numel().
  NpyArray a;
  a.descr = "<f4";
  a.shape = {0, int64_t(1) << 40, int64_t(1) << 40};
  EXPECT_EQ(a.numel(), 0);
  EXPECT_TRUE(a.to_vector<float>().empty());
}

TEST(Npz, ReadsSavezAndSavezCompressedWithObjectArraysSkipped) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("npz");
  python_or_fail(std::string(kMakeArrays) + R"PY(
import sys, os
a = arrays()
a['objects'] = np.array([{'a': 1}, 'text', None], dtype=object)
np.savez(os.path.join(sys.argv[1], 'stored.npz'), **a)
np.savez_compressed(os.path.join(sys.argv[1], 'deflate.npz'), **a)
)PY",
                 {dir.path().string()});
  for (const char* f : {"stored.npz", "deflate.npz"}) {
    SCOPED_TRACE(f);
    std::vector<std::string> skipped;
    const NpzMap m = read_npz(dir / f, &skipped);
    EXPECT_EQ(skipped, std::vector<std::string>{"objects"});
    EXPECT_EQ(m.size(), 20u);
    EXPECT_EQ(m.count("objects"), 0u);
    for (const auto& [k, a] : m) check_array(k, a);
  }
}

TEST(Npz, TextArraysAsAmassWritesThem) {
  // AMASS stores gender as a 0-d unicode array; GRAB and older files use bytes ('|S').
  SPA_REQUIRE_NUMPY();
  TempDir dir("npztext");
  python_or_fail(R"PY(
import sys, os, numpy as np
np.savez(os.path.join(sys.argv[1], 't.npz'), gender=np.array('female'), names=np.array(['a', 'b\u00e9c', 'xyz']),
         big=np.array(['be'], dtype='>U3'), raw=np.array([b'male', b'ne']), x=np.zeros(2))
)PY",
                 {dir.path().string()});
  const NpzMap m = read_npz(dir / "t.npz");
  ASSERT_EQ(m.size(), 5u);
  EXPECT_TRUE(m.at("gender").is_text());
  EXPECT_EQ(m.at("gender").to_strings(), std::vector<std::string>{"female"});
  EXPECT_EQ(m.at("names").to_strings(), (std::vector<std::string>{"a", "b\xc3\xa9" "c", "xyz"}));
  EXPECT_EQ(m.at("big").to_strings(), std::vector<std::string>{"be"});
  EXPECT_EQ(m.at("raw").to_strings(), (std::vector<std::string>{"male", "ne"}));
  EXPECT_THROW(m.at("gender").to_vector<float>(), Error);
  EXPECT_THROW(m.at("x").to_strings(), Error);
}

TEST(Npz, OurWriterIsReadByNumpy) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("npzw");
  NpzMap m;
  std::vector<float> f(12);
  std::vector<double> d(12);
  std::vector<int32_t> i4(12);
  std::vector<int64_t> i8(12);
  std::vector<uint8_t> u1(12);
  std::vector<uint32_t> u4(12);
  std::vector<uint64_t> u8(12);
  bool b1[12];
  for (int i = 0; i < 12; ++i) {
    f[i] = i * 0.25f - 1.5f;
    d[i] = i * 0.125 - 0.5;
    i4[i] = i * 3 - 7;
    i8[i] = (int64_t(1) << 40) + i;
    u1[i] = static_cast<uint8_t>(i * 20);
    u4[i] = (uint32_t(1) << 31) + i;
    u8[i] = (uint64_t(1) << 63) + i;
    b1[i] = i % 3 == 0;
  }
  m["f4"] = make_npy({3, 4}, f.data());
  m["f8"] = make_npy({3, 4}, d.data());
  m["i4"] = make_npy({3, 4}, i4.data());
  m["i8"] = make_npy({3, 4}, i8.data());
  m["u1"] = make_npy({3, 4}, u1.data());
  m["u4"] = make_npy({3, 4}, u4.data());
  m["u8"] = make_npy({3, 4}, u8.data());
  m["b1"] = make_npy({3, 4}, b1);
  m["scalar"] = make_npy<float>({}, f.data() + 2);
  m["empty"] = make_npy<float>({0, 3}, nullptr);
  std::vector<double> fo(24);
  for (int i = 0; i < 24; ++i) fo[i] = i;  // arange(24) in Fortran layout of shape (2,3,4)
  m["fortran"] = make_npy({2, 3, 4}, fo.data());
  m["fortran"].fortran_order = true;
  write_npz(dir / "stored.npz", m, false);
  write_npz(dir / "deflate.npz", m, true);
  write_npz(dir / "zip64.npz", m, NpzWriteOptions{true, true});
  write_npz(dir / "zip64_stored.npz", m, NpzWriteOptions{false, true});
  write_npy(dir / "single.npy", m["u8"]);
  const std::string out = python_or_fail(std::string(kMakeArrays) + R"PY(
import sys, os
want = arrays()
want['scalar'] = np.array(-1.0, dtype='<f4')
want['fortran'] = np.arange(24, dtype='<f8').reshape(2, 3, 4, order='F')
for name in ['stored.npz', 'deflate.npz', 'zip64.npz', 'zip64_stored.npz']:
    z = np.load(os.path.join(sys.argv[1], name))
    assert sorted(z.files) == sorted(['f4', 'f8', 'i4', 'i8', 'u1', 'u4', 'u8', 'b1', 'scalar', 'empty', 'fortran']), z.files
    for k in z.files:
        a = z[k]
        assert a.dtype == want[k].dtype, (name, k, a.dtype)
        assert a.shape == want[k].shape, (name, k, a.shape)
        assert np.array_equal(a, want[k]), (name, k, a, want[k])
    assert z['fortran'].flags.f_contiguous
single = np.load(os.path.join(sys.argv[1], 'single.npy'))
assert np.array_equal(single, want['u8'])
print('ok')
)PY",
                                         {dir.path().string()});
  EXPECT_NE(out.find("ok"), std::string::npos) << out;
  // And our reader reads all of them back.
  for (const char* name : {"stored.npz", "deflate.npz", "zip64.npz", "zip64_stored.npz"}) {
    const NpzMap r = read_npz(dir / name);
    ASSERT_EQ(r.size(), m.size()) << name;
    for (const auto& [k, a] : m) {
      EXPECT_EQ(r.at(k).data, a.data) << name << ":" << k;
      EXPECT_EQ(r.at(k).shape, a.shape) << name << ":" << k;
    }
    EXPECT_EQ(r.at("fortran").to_vector<double>()[1], 6.0);  // C element (0,0,1) = F offset 1 * 6
  }
}

// A member written exactly as numpy writes one (ZIP64 extra field, 0xFFFFFFFF sizes in the local
// header), plus a central directory that also defers sizes and offset to ZIP64 as a > 4 GiB member would.
TEST(Npz, Zip64HeadersAsNumpyWritesThem) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("npz64");
  python_or_fail(R"PY(
import sys, os, zipfile, numpy as np
a = np.arange(10, dtype='<f8')
p = os.path.join(sys.argv[1], 'numpy.npz')
np.savez(p, a=a)
raw = bytearray(open(p, 'rb').read())
# numpy forces ZIP64: the local header carries a 0x0001 extra field with both sizes.
assert raw[30 + 5: 30 + 5 + 2] == b'\x01\x00', raw[:60]
# A member over 4 GiB has 0xFFFFFFFF in the local header's size fields; numpy still loads it.
raw[18:26] = b'\xff' * 8
open(os.path.join(sys.argv[1], 'big_style.npz'), 'wb').write(raw)
assert np.array_equal(np.load(os.path.join(sys.argv[1], 'big_style.npz'))['a'], a)
)PY",
                 {dir.path().string()});
  for (const char* f : {"numpy.npz", "big_style.npz"}) {
    const NpzMap m = read_npz(dir / f);
    EXPECT_EQ(m.at("a").to_vector<double>()[9], 9.0) << f;
  }
}

TEST(Npz, MalformedInputsGiveClearErrors) {
  TempDir dir("npzbad");
  std::vector<float> f(64);
  for (int i = 0; i < 64; ++i) f[i] = static_cast<float>(i);
  NpzMap m;
  m["x"] = make_npy({8, 8}, f.data());
  const auto stored = serialize_npz(m, {false, false});
  const auto deflated = serialize_npz(m, {true, true});

  // Every truncation fails with spa::Error (never a crash).
  for (const auto* bytes : {&stored, &deflated})
    for (size_t n = 0; n < bytes->size(); ++n)
      EXPECT_THROW(parse_npz(bytes->data(), n, "cut.npz"), Error) << n;

  // Bad CRC: flip a data byte of the STORED member.
  auto bad = stored;
  bad[bad.size() / 2] ^= 0x40;
  try {
    parse_npz(bad.data(), bad.size(), "bad.npz");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.npz:x.npy"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("CRC"), std::string::npos) << e.what();
  }
  // Corrupt DEFLATE stream.
  bad = deflated;
  for (size_t i = 60; i < 80; ++i) bad[i] ^= 0xA5;
  EXPECT_THROW(parse_npz(bad.data(), bad.size(), "bad.npz"), Error);

  // Unsupported dtype and size mismatch in a .npy.
  NpyArray c = m["x"];
  auto npy = serialize_npy(c);
  std::string s(npy.begin(), npy.end());
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = s;
    t.replace(t.find(from), from.size(), to);
    return std::vector<uint8_t>(t.begin(), t.end());
  };
  try {
    parse_npy(replaced("'<f4'", "'<c8'"), "c.npy");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unsupported dtype '<c8'"), std::string::npos) << e.what();
  }
  try {
    parse_npy(replaced("(8, 8)", "(9, 8)"), "s.npy");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("s.npy"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(9, 8)"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_npy(replaced("(8, 8)", "(99999999999, 99999999999, 99999999999)"), "o.npy"), Error);
  EXPECT_THROW(parse_npy(replaced("'fortran_order'", "'fortran_ordeR'"), "k.npy"), Error);
  for (size_t n = 0; n < npy.size(); ++n)
    EXPECT_THROW(parse_npy(npy.data(), n, "cut.npy"), Error) << n;
  // Missing file names the path.
  try {
    read_npz(dir / "missing.npz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.npz"), std::string::npos);
  }
}

TEST(NpyTorch, RoundTripsEveryTensorDtype) {
  for (auto st : {torch::kFloat32, torch::kFloat64, torch::kInt8, torch::kInt16, torch::kInt32, torch::kInt64,
                  torch::kUInt8, torch::kBool}) {
    const auto t = (torch::arange(24).reshape({2, 3, 4}) % 7).to(st);
    const NpyArray a = tensor_to_npy(t.transpose(0, 2));  // non-contiguous input
    EXPECT_EQ(a.shape, (std::vector<int64_t>{4, 3, 2}));
    const auto back = npy_to_tensor(parse_npy(serialize_npy(a), "t.npy"));
    EXPECT_EQ(back.scalar_type(), st);
    EXPECT_TRUE(torch::equal(back, t.transpose(0, 2).contiguous())) << c10::toString(st);
  }
  // Fortran order and big-endian convert on the way in.
  std::vector<double> v(6);
  for (int i = 0; i < 6; ++i) v[i] = i;
  NpyArray f = make_npy({2, 3}, v.data());
  f.fortran_order = true;
  const auto t = npy_to_tensor(f);
  EXPECT_EQ(t[0][1].item<double>(), 2.0);
  EXPECT_EQ(t[1][0].item<double>(), 1.0);
  NpyArray be;
  be.descr = ">i4";
  be.shape = {2};
  be.data = {0, 0, 1, 2, 0xff, 0xff, 0xff, 0xfe};
  const auto tb = npy_to_tensor(be);
  EXPECT_EQ(tb[0].item<int32_t>(), 258);
  EXPECT_EQ(tb[1].item<int32_t>(), -2);
}

}  // namespace
}  // namespace spa::io
