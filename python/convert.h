// numpy <-> spa conversions shared by the bindings. Arrays coming in are checked here (dtype,
// shape, finite values) so that a bad argument raises ValueError naming it, expected and actual;
// arrays going out are float32 / int64 / uint8 C-contiguous copies that Python owns.
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>  // std::vector / std::array arguments and results
#include <torch/types.h>

#include <string>
#include <vector>

#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"
#include "spa/core/json.h"
#include "spa/core/mesh.h"
#include "spa/io/npy.h"

namespace spa::python {

namespace py = pybind11;
// forcecast: float64 (numpy's default) and integer inputs convert to float32, as torch.as_tensor
// with dtype=float32 would; without it numpy refuses the narrowing and ensure() returns null.
using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;

// Raised as FileNotFoundError (errno ENOENT, filename set) by the translator of errors.cpp.
struct FileNotFound : std::runtime_error {
  FileNotFound(const std::string& what, const std::string& path);
  std::string path;
};

// Raised as MemoryError by the translator of errors.cpp (may be thrown without the GIL).
struct MemoryNeeded : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Bytes this process may still allocate: MemAvailable of /proc/meminfo, or less when a cgroup
// (memory.max) limits it.
double available_memory();
// MemoryNeeded "<what> needs about X GiB (N bytes) of memory; Y GiB is available" when `bytes`
// (an estimate made before allocating, in double so that it cannot overflow) exceeds
// available_memory().
void require_memory(double bytes, const std::string& what);
// "1.5 GiB", "12 MiB", "800 bytes".
std::string bytes_str(double bytes);

// "(2, 63)", as numpy prints shapes.
std::string shape_str(const py::array& a);
// `obj` (any array_like of real numbers) as a float32 C-contiguous array (a copy only when the
// dtype or layout differ). ValueError naming `what` for non-numeric, complex or boolean dtypes,
// and for NaN / inf when `finite`.
FloatArray float_array(const py::handle& obj, const std::string& what, bool finite = true);
// Integer array_like as int64 (ValueError for other dtypes).
IntArray int_array(const py::handle& obj, const std::string& what);

// Copies (float32 tensors become float32 arrays, integral ones int64).
torch::Tensor to_tensor(const FloatArray& a);
py::array from_tensor(const torch::Tensor& t);
py::array from_matrix(const MatX3f& m);
py::array from_matrix(const MatX3i& m);
py::array from_matrix(const MatX3u8& m);
template <class T>
py::array from_vector(const std::vector<T>& v) {
  return py::array_t<T>(static_cast<py::ssize_t>(v.size()), v.data());
}

// What a path argument must name. Input files must be regular files (a directory, FIFO, socket or
// device such as /dev/zero is refused before anything opens it: a FIFO would block open(), /dev/zero
// never end); outputs may be missing, else must be of their kind, and their first existing parent
// must be a folder.
enum class PathKind { InputFile, InputDir, InputFileOrDir, OutputFile, OutputDir };
// A path argument (str, bytes or os.PathLike): TypeError naming `what` for other types, ValueError
// for a NUL byte or a path of the wrong kind, FileNotFound for a missing input.
fs::path to_path(const py::handle& obj, const std::string& what, PathKind kind);

// Scalar arguments taken as py::object (None has a meaning there): TypeError naming `what` for
// other types, ValueError for integers outside int64.
std::string str_arg(const py::handle& obj, const std::string& what);
int64_t int_arg(const py::handle& obj, const std::string& what);

// nlohmann JSON <-> Python objects (dicts, lists, numbers, strings, None).
py::object json_to_py(const Json& j);
Json py_to_json(const py::handle& obj, const std::string& what);

// .npy arrays as numpy arrays (dtype and Fortran order kept) and back (any numeric dtype).
py::array npy_to_numpy(const io::NpyArray& a);
io::NpyArray numpy_to_npy(const py::handle& obj, const std::string& what);

// A mesh from a dict (vertices, faces, normals, colors, labels as read_ply returns), a tuple
// (V, F[, colours]) as Avatar.mesh returns, or a [N,3] array of points. Checked with validate_mesh.
Mesh mesh_from_py(const py::handle& obj, const std::string& what);
py::dict mesh_to_py(const Mesh& mesh);

// SMPL-X parameters from keyword arrays (the smplx / X-Humans names). Each may be (N,), (B,N) or
// (B,K,3) with 3K = N, float of any precision; rows are B or 1 (broadcast); missing ones are zero;
// B is the largest row count given, else `default_batch`. Widths: betas / expression up to the
// model's components (any width without a model; default widths when missing), hands
// widths.hands, the rest 3 or 63.
// ValueError names the key, the expected and the actual shape. Before allocating, MemoryNeeded
// when B rows of the parameters plus `bytes_per_row` (what the caller allocates per row) exceed
// the memory available; the message names the key that set B (or `batch_from` when none did).
struct ParamWidths {
  int64_t betas = 10, expression = 10, hands = 45;
};
body::SmplxParams params_from_py(const py::dict& kwargs, const body::SmplxModel* model, const ParamWidths& widths,
                                 int64_t default_batch, const std::string& what, double bytes_per_row = 0,
                                 const std::string& batch_from = "the default batch size");
// The X-Humans keys of SmplxParams, in file order.
const std::vector<std::string>& param_keys();
py::dict params_to_py(const body::SmplxParams& params);

}  // namespace spa::python
