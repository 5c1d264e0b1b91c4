// The pickle VM against pickles written by Python (protocols 0-5), and our writer read back by
// Python's pickle.load with values compared.
#include <gtest/gtest.h>

#include <fstream>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/io/pickle.h"
#include "test_util.h"

namespace spa::io {
namespace {

using test::run_python;
using test::TempDir;

std::string python_ok(const std::string& script, const std::vector<std::string>& args) {
  std::string out;
  const int rc = run_python(script, args, &out);
  EXPECT_EQ(rc, 0) << "python failed:\n" << out;
  return out;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kObject = R"PY(
import sys, os, pickle, collections, types
import numpy as np
import scipy.sparse as sp
def make():
    dense = np.array([[0, 1.5, 0, 0], [2.0, 0, 0, -1.0], [0, 0, 3.0, 0]])
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    return {
        'str': 'hello', 'unicode': 'h\u00e9llo \u2713', 'bytes': b'\x00\xffabc', 'empty_bytes': b'',
        'bytearray': bytearray(b'xyz'),
        'int': 42, 'neg': -7, 'big': 2**40, 'min64': -2**63, 'float': 3.25, 'none': None, 't': True, 'f': False,
        'list': [1, 2.5, 'x', [3, [4]]], 'tuple': (1, 'a'), 'nested': {'a': {'b': {'c': [1, 2, 3]}}},
        'intkeys': {1: 'one', 2: 'two'}, 'set': {7}, 'ordered': collections.OrderedDict([('z', 1), ('a', 2)]),
        'f4': a, 'f8': np.linspace(0, 1, 5), 'i4': np.array([-1, 2, 3], dtype=np.int32),
        'i8': np.array([[2**40, -5]], dtype=np.int64), 'u1': np.array([0, 255], dtype=np.uint8),
        'u4': np.array([2**32 - 1], dtype=np.uint32), 'b1': np.array([True, False, True]),
        'be': np.array([1.5, -2.0], dtype='>f8'), 'fortran': np.asfortranarray(np.arange(6.0).reshape(2, 3)),
        'empty': np.zeros((0, 3), dtype=np.float32),
        'scalar_f8': np.float64(2.5), 'scalar_i8': np.int64(-3), 'scalar_f4': np.float32(1.5),
        'shared': (a, a),
        'csc': sp.csc_matrix(dense), 'csr': sp.csr_matrix(dense), 'coo': sp.coo_matrix(dense),
    }
)PY";

void check_object(const PyValue& v, int protocol) {
  SCOPED_TRACE("protocol " + std::to_string(protocol));
  ASSERT_EQ(v.kind(), PyValue::Kind::Dict);
  EXPECT_EQ(v.at("str").as_str(), "hello");
  EXPECT_EQ(v.at("unicode").as_str(), "h\xc3\xa9llo \xe2\x9c\x93");
  EXPECT_EQ(v.at("bytes").kind(), PyValue::Kind::Bytes);
  EXPECT_EQ(v.at("bytes").as_str(), std::string("\x00\xff" "abc", 5));
  EXPECT_EQ(v.at("empty_bytes").as_str(), "");
  EXPECT_EQ(v.at("bytearray").as_str(), "xyz");
  EXPECT_EQ(v.at("int").as_int(), 42);
  EXPECT_EQ(v.at("neg").as_int(), -7);
  EXPECT_EQ(v.at("big").as_int(), int64_t(1) << 40);
  EXPECT_EQ(v.at("min64").as_int(), std::numeric_limits<int64_t>::min());
  EXPECT_EQ(v.at("float").as_float(), 3.25);
  EXPECT_TRUE(v.at("none").is_none());
  EXPECT_EQ(v.at("t").kind(), PyValue::Kind::Bool);
  EXPECT_TRUE(v.at("t").as_bool());
  EXPECT_FALSE(v.at("f").as_bool());
  const auto& l = v.at("list").list();
  ASSERT_EQ(l.size(), 4u);
  EXPECT_EQ(l[1].as_float(), 2.5);
  EXPECT_EQ(l[3].list()[1].list()[0].as_int(), 4);
  EXPECT_EQ(v.at("tuple").kind(), PyValue::Kind::Tuple);
  EXPECT_EQ(v.at("tuple").list()[1].as_str(), "a");
  EXPECT_EQ(v.at("nested").at("a").at("b").at("c").list()[2].as_int(), 3);
  ASSERT_EQ(v.at("intkeys").dict().size(), 2u);
  EXPECT_EQ(v.at("intkeys").dict()[1].first.as_int(), 2);
  EXPECT_EQ(v.at("intkeys").dict()[1].second.as_str(), "two");
  EXPECT_EQ(v.at("set").list()[0].as_int(), 7);
  EXPECT_EQ(v.at("ordered").keys(), (std::vector<std::string>{"z", "a"}));

  const NpyArray& f4 = v.at("f4").as_array();
  EXPECT_EQ(f4.descr, "<f4");
  EXPECT_EQ(f4.shape, (std::vector<int64_t>{3, 4}));
  EXPECT_EQ(f4.to_vector<float>()[11], 11.f);
  EXPECT_EQ(v.at("f8").as_array().to_vector<double>(), (std::vector<double>{0, 0.25, 0.5, 0.75, 1}));
  EXPECT_EQ(v.at("i4").as_array().to_vector<int32_t>(), (std::vector<int32_t>{-1, 2, 3}));
  EXPECT_EQ(v.at("i8").as_array().shape, (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(v.at("i8").as_array().to_vector<int64_t>()[0], int64_t(1) << 40);
  EXPECT_EQ(v.at("u1").as_array().to_vector<int>(), (std::vector<int>{0, 255}));
  EXPECT_EQ(v.at("u4").as_array().to_vector<uint32_t>()[0], 4294967295u);
  EXPECT_EQ(v.at("b1").as_array().descr, "|b1");
  EXPECT_EQ(v.at("b1").as_array().to_vector<int>(), (std::vector<int>{1, 0, 1}));
  EXPECT_EQ(v.at("be").as_array().descr, ">f8");
  EXPECT_EQ(v.at("be").as_array().to_vector<double>(), (std::vector<double>{1.5, -2.0}));
  EXPECT_EQ(v.at("fortran").as_array().to_vector<double>(), (std::vector<double>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(v.at("empty").as_array().shape, (std::vector<int64_t>{0, 3}));
  EXPECT_EQ(v.at("scalar_f8").as_float(), 2.5);
  EXPECT_EQ(v.at("scalar_i8").as_int(), -3);
  EXPECT_EQ(v.at("scalar_f4").as_float(), 1.5);
  EXPECT_EQ(v.at("scalar_f4").as_array().descr, "<f4");
  EXPECT_EQ(v.at("shared").list()[1].as_array().to_vector<float>()[5], 5.f);
  const std::vector<double> dense = {0, 1.5, 0, 0, 2.0, 0, 0, -1.0, 0, 0, 3.0, 0};
  for (const char* k : {"csc", "csr", "coo"}) {
    const NpyArray& d = v.at(k).as_array();
    EXPECT_EQ(d.shape, (std::vector<int64_t>{3, 4})) << k;
    EXPECT_EQ(d.to_vector<double>(), dense) << k;
  }
}

TEST(Pickle, ReadsPythonPicklesOfEveryProtocol) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("pkl");
  python_ok(std::string(kObject) + R"PY(
for p in range(6):
    with open(os.path.join(sys.argv[1], 'p%d.pkl' % p), 'wb') as f:
        pickle.dump(make(), f, protocol=p)
)PY",
            {dir.path().string()});
  for (int p = 0; p <= 5; ++p) check_object(read_pickle(dir / ("p" + std::to_string(p) + ".pkl")), p);
}

TEST(Pickle, Protocol5OutOfBandBuffersAndNumpy2Paths) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("pkl5");
  python_ok(R"PY(
import sys, os, pickle, numpy as np
d = sys.argv[1]
obj = {'a': np.arange(6, dtype=np.float32).reshape(2, 3), 'b': np.asfortranarray(np.arange(6.0).reshape(2, 3)),
       'ro': np.frombuffer(b'\x01\x00\x00\x00\x02\x00\x00\x00', dtype='<i4')}
bufs = []
open(os.path.join(d, 'oob.pkl'), 'wb').write(pickle.dumps(obj, protocol=5, buffer_callback=bufs.append))
for i, b in enumerate(bufs):
    open(os.path.join(d, 'buf%d.bin' % i), 'wb').write(b.raw())
print(len(bufs))
# numpy >= 2 writes numpy._core paths; rewrite a protocol-2 pickle the same way (GLOBAL is text).
p2 = pickle.dumps({'a': obj['a'], 's': np.float64(4.5)}, protocol=2)
assert b'numpy.core.multiarray' in p2
open(os.path.join(d, 'np2.pkl'), 'wb').write(p2.replace(b'numpy.core.multiarray', b'numpy._core.multiarray'))
)PY",
            {dir.path().string()});
  std::vector<std::vector<uint8_t>> buffers;
  for (int i = 0; fs::exists(dir / ("buf" + std::to_string(i) + ".bin")); ++i)
    buffers.push_back(read_file_bytes(dir / ("buf" + std::to_string(i) + ".bin")));
  ASSERT_EQ(buffers.size(), 3u);
  PickleReadOptions opt;
  opt.buffers = &buffers;
  const PyValue v = read_pickle(dir / "oob.pkl", opt);
  EXPECT_EQ(v.at("a").as_array().to_vector<float>(), (std::vector<float>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(v.at("a").as_array().shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(v.at("b").as_array().to_vector<double>(), (std::vector<double>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(v.at("ro").as_array().to_vector<int>(), (std::vector<int>{1, 2}));
  const std::string err = error_of([&] { read_pickle(dir / "oob.pkl"); });
  EXPECT_NE(err.find("NEXT_BUFFER"), std::string::npos) << err;
  const PyValue v2 = read_pickle(dir / "np2.pkl");
  EXPECT_EQ(v2.at("a").as_array().to_vector<float>()[4], 4.f);
  EXPECT_EQ(v2.at("s").as_float(), 4.5);
}

const char* kChumpy = R"PY(
import sys, os, pickle, types, numpy as np
chumpy = types.ModuleType('chumpy')
ch = types.ModuleType('chumpy.ch')
class Ch(object):
    def __init__(self, x):
        self.x = x
        self._dirty_vars = set(['x'])
        self.label = 'shapedirs'
class Select(object):
    def __init__(self):
        self.idxs = [1, 2]
Ch.__module__ = 'chumpy.ch'
Select.__module__ = 'chumpy.ch'
ch.Ch = Ch
ch.Select = Select
chumpy.ch = ch
sys.modules['chumpy'] = chumpy
sys.modules['chumpy.ch'] = ch
)PY";

TEST(Pickle, ChumpyArraysAreRecoveredOrRejectedClearly) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("pklch");
  python_ok(std::string(kChumpy) + R"PY(
for p in [0, 2, 4]:
    sd = np.arange(24.0).reshape(2, 3, 4)
    data = {'shapedirs': Ch(sd), 'f': np.array([[0, 1, 2]], dtype=np.uint32), 'bs_type': 'lrotmin'}
    s = pickle.dumps(data, protocol=p)
    assert b'chumpy.ch' in s
    open(os.path.join(sys.argv[1], 'model%d.pkl' % p), 'wb').write(s)
open(os.path.join(sys.argv[1], 'select.pkl'), 'wb').write(pickle.dumps({'s': Select()}, protocol=2))
)PY",
            {dir.path().string()});
  for (int p : {0, 2, 4}) {
    const PyValue v = read_pickle(dir / ("model" + std::to_string(p) + ".pkl"));
    const NpyArray& sd = v.at("shapedirs").as_array();
    EXPECT_EQ(sd.shape, (std::vector<int64_t>{2, 3, 4})) << p;
    EXPECT_EQ(sd.to_vector<double>()[23], 23.0) << p;
    EXPECT_EQ(v.at("f").as_array().descr, "<u4");
    EXPECT_EQ(v.at("bs_type").as_str(), "lrotmin");
  }
  const std::string err = error_of([&] { read_pickle(dir / "select.pkl"); });
  EXPECT_NE(err.find("chumpy.ch.Select"), std::string::npos) << err;
  EXPECT_NE(err.find("idxs"), std::string::npos) << err;
}

TEST(Pickle, UnknownGlobalsAreErrorsAndNeverRun) {
  TempDir dir("pklbad");
  const fs::path marker = dir / "ran";
  const std::string evil = "cos\nsystem\n(S'touch " + marker.string() + "'\ntR.";
  const std::string err = error_of([&] { parse_pickle(std::vector<uint8_t>(evil.begin(), evil.end()), "evil.pkl"); });
  EXPECT_NE(err.find("evil.pkl"), std::string::npos) << err;
  EXPECT_NE(err.find("'os.system'"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(marker));
  if (!test::have_numpy()) return;
  python_ok(R"PY(
import sys, pickle, collections
open(sys.argv[1], 'wb').write(pickle.dumps({'c': collections.Counter('ab')}, protocol=4))
)PY",
            {(dir / "counter.pkl").string()});
  const std::string err2 = error_of([&] { read_pickle(dir / "counter.pkl"); });
  EXPECT_NE(err2.find("collections.Counter"), std::string::npos) << err2;
}

TEST(Pickle, MalformedInputsGiveErrors) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("pklcut");
  python_ok(std::string(kObject) + R"PY(
open(sys.argv[1], 'wb').write(pickle.dumps(make(), protocol=4))
)PY",
            {(dir / "p4.pkl").string()});
  const auto bytes = read_file_bytes(dir / "p4.pkl");
  for (size_t n = 0; n < bytes.size(); n += 1)
    EXPECT_THROW(parse_pickle(bytes.data(), n, "cut.pkl"), Error) << n;
  // A wrong dtype inside an array.
  auto text = std::string(bytes.begin(), bytes.end());
  const std::string from = std::string("\x8c\x02" "f4", 4);
  ASSERT_NE(text.find(from), std::string::npos);
  for (size_t at; (at = text.find(from)) != std::string::npos;)  // the key 'f4' and the dtype string
    text.replace(at, from.size(), std::string("\x8c\x02" "c8", 4));
  const std::string err = error_of([&] { parse_pickle(std::vector<uint8_t>(text.begin(), text.end()), "dt.pkl"); });
  EXPECT_NE(err.find("unsupported dtype '<c8'"), std::string::npos) << err;
  // Empty input, unknown opcode, unbalanced stack.
  EXPECT_THROW(parse_pickle(std::vector<uint8_t>{}, "e.pkl"), Error);
  EXPECT_THROW(parse_pickle(std::vector<uint8_t>{0x80, 2, 0xff, '.'}, "o.pkl"), Error);
  EXPECT_THROW(parse_pickle(std::vector<uint8_t>{0x80, 2, 'a', '.'}, "u.pkl"), Error);
  EXPECT_THROW(parse_pickle(std::vector<uint8_t>{0x80, 6, 'N', '.'}, "v.pkl"), Error);
}

TEST(Pickle, SelfReferenceAndDeepNestingDoNotCrash) {
  // l = []; l.append(l): EMPTY_LIST, MEMOIZE, BINGET 0, APPEND, STOP.
  const std::vector<uint8_t> cyc = {0x80, 4, ']', 0x94, 'h', 0, 'a', '.'};
  EXPECT_NE(error_of([&] { parse_pickle(cyc, "cycle.pkl"); }).find("self-referencing"), std::string::npos);
  std::vector<uint8_t> deep = {0x80, 2};
  for (int i = 0; i < 100000; ++i) deep.push_back(']');
  for (int i = 0; i < 99999; ++i) deep.push_back('a');
  deep.push_back('.');
  const std::string err = error_of([&] { parse_pickle(deep, "deep.pkl"); });
  EXPECT_NE(err.find("nesting"), std::string::npos) << err;
  // A doubling DAG: x = [x, x] 64 times would be 2^64 nodes as a tree.
  std::vector<uint8_t> dag = {0x80, 2, ']'};
  for (int i = 0; i < 64; ++i) {
    dag.insert(dag.end(), {'q', 0, ']', '(', 'h', 0, 'h', 0, 'e'});
  }
  dag.push_back('.');
  EXPECT_THROW(parse_pickle(dag, "dag.pkl"), Error);
}

// Issue #22: the VM charges what it allocates and copies (spa/io/read_budget.h), so growth the
// input does not pay for is an error naming the file and the budget, raised before allocating.
TEST(Pickle, BudgetChargesCopiesAndRejectsGrowthEarly) {
  // d = {None: None}; then 40 x (DUP, BUILD): d.update(d) copies d into itself, 2^40 items.
  std::vector<uint8_t> dbl = {0x80, 2, '}', 'N', 'N', 's'};
  for (int i = 0; i < 40; ++i) dbl.insert(dbl.end(), {'2', 'b'});
  dbl.push_back('.');
  const std::string err = error_of([&] { parse_pickle(dbl, "doubling.pkl"); });
  EXPECT_NE(err.find("doubling.pkl: BUILD state would take the pickle reader past its memory budget"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find(fmt::format("budget {} bytes (256 x {} input bytes + 16777216 bytes allowance)",
                                 256 * dbl.size() + (16 << 20), dbl.size())),
            std::string::npos)
      << err;
  // A FRAME may not claim more bytes than follow it (Python's pickle refuses it too).
  const std::vector<uint8_t> frame = {0x80, 4, 0x95, 0xe5, 0, 0, 0, 2, 0, 0x98, 0x98, 'N', '.'};
  EXPECT_NE(error_of([&] { parse_pickle(frame, "frame.pkl"); }).find("FRAME of 10995538498815000805 bytes, but only 2 bytes follow"),
            std::string::npos);
  // Shared references: a 1000-item list memoised and referenced 50 times costs 50 slots in the
  // VM; decoded, it is copied 50 times (charged each time) and still fits the budget.
  std::vector<uint8_t> shared = {0x80, 2, ']', 'q', 0, '('};
  for (int i = 0; i < 1000; ++i) shared.insert(shared.end(), {'K', static_cast<uint8_t>(i % 256)});
  shared.insert(shared.end(), {'e', '0', '('});
  for (int i = 0; i < 50; ++i) shared.insert(shared.end(), {'h', 0});
  shared.insert(shared.end(), {'t', '.'});
  const PyValue t = parse_pickle(shared, "shared.pkl");
  ASSERT_EQ(t.list().size(), 50u);
  EXPECT_EQ(t.list()[49].list().size(), 1000u);
  // An ordinary pickle of many small objects (300,000 ints, ~600 kB) is well inside the budget.
  std::vector<uint8_t> ints = {0x80, 2, ']'};
  for (int b = 0; b < 300; ++b) {
    ints.push_back('(');
    for (int i = 0; i < 1000; ++i) ints.insert(ints.end(), {'K', static_cast<uint8_t>(i % 256)});
    ints.push_back('e');
  }
  ints.push_back('.');
  EXPECT_EQ(parse_pickle(ints, "ints.pkl").list().size(), 300000u);
}

TEST(Pickle, OurWriterIsReadByPython) {
  SPA_REQUIRE_NUMPY();
  TempDir dir("pklw");
  PyValue v = PyValue::make_dict();
  std::vector<float> betas = {0.5f, -1.25f, 2.f, 0.f, 1e-3f, 3.f, -2.f, 1.f, 0.25f, 7.f};
  v.set("betas", make_npy({1, 10}, betas.data()));
  std::vector<double> pose(63);
  for (int i = 0; i < 63; ++i) pose[i] = 0.01 * i - 0.3;
  v.set("body_pose", make_npy({63}, pose.data()));
  std::vector<int64_t> faces = {0, 1, 2, 2, 3, 0};
  v.set("faces", make_npy({2, 3}, faces.data()));
  std::vector<uint8_t> u = {0, 128, 255};
  v.set("u1", make_npy({3}, u.data()));
  bool mask[2] = {true, false};
  v.set("mask", make_npy({2}, mask));
  NpyArray fo = make_npy({2, 3}, pose.data());
  fo.fortran_order = true;
  v.set("fortran", fo);
  NpyArray be;
  be.descr = ">i4";
  be.shape = {2};
  be.data = {0, 0, 1, 2, 0xff, 0xff, 0xff, 0xfe};
  v.set("be", be);
  v.set("scalar0d", make_npy<double>({}, pose.data() + 40));
  v.set("gender", "neutral");
  v.set("uni", "h\xc3\xa9llo");
  v.set("n", int64_t(-123456789012));
  v.set("small", 7);
  v.set("x", 0.1);
  v.set("none", PyValue());
  v.set("flag", true);
  v.set("blob", PyValue::make_bytes(std::string("\x00\x80\xff", 3)));
  v.set("seq", PyValue::make_list({1, "two", PyValue::make_tuple({3.5, PyValue()})}));
  PyValue nested = PyValue::make_dict();
  nested.set("inner", PyValue::make_list({}));
  v.set("nested", nested);
  write_pickle(dir / "ours.pkl", v);
  const std::string out = python_ok(R"PY(
import sys, pickle, numpy as np
d = pickle.load(open(sys.argv[1], 'rb'))
b = np.array([0.5, -1.25, 2, 0, 1e-3, 3, -2, 1, 0.25, 7], dtype=np.float32).reshape(1, 10)
assert d['betas'].dtype == np.float32 and np.array_equal(d['betas'], b), d['betas']
pose = np.arange(63) * 0.01 - 0.3
assert d['body_pose'].dtype == np.float64 and np.array_equal(d['body_pose'], pose)
assert d['faces'].dtype == np.int64 and d['faces'].tolist() == [[0, 1, 2], [2, 3, 0]]
assert d['u1'].dtype == np.uint8 and d['u1'].tolist() == [0, 128, 255]
assert d['mask'].dtype == np.bool_ and d['mask'].tolist() == [True, False]
assert d['fortran'].flags.f_contiguous and np.array_equal(d['fortran'], pose[:6].reshape(2, 3, order='F'))
assert d['be'].tolist() == [258, -2]  # numpy itself loads pickled '>i4' as native int32
assert d['scalar0d'].shape == () and d['scalar0d'] == pose[40]
assert d['gender'] == 'neutral' and d['uni'] == 'h\u00e9llo'
assert d['n'] == -123456789012 and d['small'] == 7 and d['x'] == 0.1 and d['none'] is None and d['flag'] is True
assert d['blob'] == b'\x00\x80\xff'
assert d['seq'] == [1, 'two', (3.5, None)]
assert d['nested'] == {'inner': []}
assert list(d.keys())[0] == 'betas'
print('ok')
)PY",
                                    {(dir / "ours.pkl").string()});
  EXPECT_NE(out.find("ok"), std::string::npos) << out;
  // And back through our reader.
  const PyValue r = read_pickle(dir / "ours.pkl");
  EXPECT_EQ(r.at("betas").as_array().data, v.at("betas").as_array().data);
  EXPECT_EQ(r.at("be").as_array().to_vector<int>(), (std::vector<int>{258, -2}));
  EXPECT_EQ(r.at("fortran").as_array().to_vector<double>(), fo.to_vector<double>());
  EXPECT_EQ(r.at("blob").as_str(), std::string("\x00\x80\xff", 3));
  EXPECT_EQ(r.at("seq").list()[2].list()[0].as_float(), 3.5);
  EXPECT_EQ(r.keys(), v.keys());
}

}  // namespace
}  // namespace spa::io
