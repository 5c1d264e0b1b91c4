// spa.io: spa's file readers and writers (io/) from Python: the bounded, code-free pickle reader
// and the npz / PLY codecs the CLI uses, so Python sees exactly what spa reads.
#include <fmt/format.h>

#include "bindings.h"
#include "convert.h"
#include "spa/io/npz.h"
#include "spa/io/pickle.h"
#include "spa/io/ply.h"

namespace spa::python {

namespace {

py::object pickle_to_py(const io::PyValue& v) {
  using K = io::PyValue::Kind;
  switch (v.kind()) {
    case K::None: return py::none();
    case K::Bool: return py::bool_(v.as_bool());
    case K::Int: return py::int_(v.as_int());
    case K::Float: return py::float_(v.as_float());
    case K::Str: return py::str(v.as_str());
    case K::Bytes: return py::bytes(v.as_str());
    case K::Array: return npy_to_numpy(v.as_array());
    case K::List:
    case K::Tuple: {
      py::list items;
      for (const auto& e : v.list()) items.append(pickle_to_py(e));
      return v.kind() == K::List ? py::object(items) : py::object(py::tuple(items));
    }
    case K::Dict: {
      py::dict d;
      for (const auto& [key, value] : v.dict()) d[pickle_to_py(key)] = pickle_to_py(value);
      return d;
    }
  }
  return py::none();
}

py::dict read_npz(const py::object& path_obj) {
  const fs::path path = to_path(path_obj, "spa.io.read_npz path", PathKind::InputFile);
  io::NpzMap arrays;
  {
    py::gil_scoped_release release;
    arrays = io::read_npz(path);
  }
  py::dict d;
  for (const auto& [name, a] : arrays) d[py::str(name)] = npy_to_numpy(a);
  return d;
}

void write_npz(const py::object& path_obj, const py::dict& arrays, bool compress) {
  const fs::path path = to_path(path_obj, "spa.io.write_npz path", PathKind::OutputFile);
  io::NpzMap map;
  for (auto kv : arrays) {
    const auto name = py::str(kv.first).cast<std::string>();
    // A member name is a file name inside the zip: "../x" or "a/b" would be a path to unzip tools.
    if (name.empty() || name.find_first_of(std::string("/\\\0", 3)) != std::string::npos || name == "." || name == "..")
      throw py::value_error(fmt::format("spa.io.write_npz arrays: name {} is not a plain file name (no '/', '\\', "
                                        "NUL, not empty)", py::repr(kv.first).cast<std::string>()));
    map[name] = numpy_to_npy(kv.second, "spa.io.write_npz arrays['" + name + "']");
  }
  py::gil_scoped_release release;
  io::write_npz(path, map, compress);
}

py::object read_pickle(const py::object& path_obj) {
  const fs::path path = to_path(path_obj, "spa.io.read_pickle path", PathKind::InputFile);
  io::PyValue v;
  {
    py::gil_scoped_release release;
    v = io::read_pickle(path);
  }
  return pickle_to_py(v);
}

py::dict read_ply(const py::object& path_obj) {
  const fs::path path = to_path(path_obj, "spa.io.read_ply path", PathKind::InputFile);
  Mesh mesh;
  {
    py::gil_scoped_release release;
    mesh = io::read_ply(path);
  }
  return mesh_to_py(mesh);
}

void write_ply(const py::object& path_obj, const py::object& mesh_obj, bool binary) {
  const fs::path path = to_path(path_obj, "spa.io.write_ply path", PathKind::OutputFile);
  const Mesh mesh = mesh_from_py(mesh_obj, "spa.io.write_ply mesh");
  py::gil_scoped_release release;
  io::write_ply(path, mesh, binary);
}

}  // namespace

void bind_io(py::module_& m) {
  py::module_ io = m.def_submodule("io", "spa's file readers and writers (npz, pickle, PLY).");
  // `from spa.io import read_ply` needs the submodule in sys.modules.
  py::module_::import("sys").attr("modules")["spa.io"] = io;
  io.def("read_npz", &read_npz, py::arg("path"),
         R"(Reads an .npz with spa's reader.

Parameters
----------
path : str, bytes or os.PathLike
    A regular file.

Returns
-------
dict
    {name: ndarray} with the stored dtypes and shapes (object arrays are skipped).)");
  io.def("write_npz", &write_npz, py::arg("path"), py::arg("arrays"), py::arg("compress") = true,
         R"(Writes arrays as an .npz that numpy.load reads.

Parameters
----------
path : str, bytes or os.PathLike
    A new file or a regular file (not a folder, FIFO or device).
arrays : dict
    {name: array_like}: numeric or bool arrays of any shape and layout, up to 32 dimensions; names
    without '/', '\' or NUL.
compress : bool
    Deflate each array.)");
  io.def("read_pickle", &read_pickle, py::arg("path"),
         R"(Reads a pickle of data without running code.

Parameters
----------
path : str, bytes or os.PathLike
    A regular file.

Returns
-------
object
    Dicts, lists, numbers, strings and numpy arrays (scipy sparse matrices made dense); any other
    global raises spa.Error.)");
  io.def("read_ply", &read_ply, py::arg("path"),
         R"(Reads a PLY mesh or point cloud.

Parameters
----------
path : str, bytes or os.PathLike
    A regular file (ASCII or binary PLY).

Returns
-------
dict
    'vertices' (V, 3) float32 (metres for spa's files), 'faces' (F, 3) int64, and when present
    'normals' (V, 3) float32, 'colors' (V, 3) uint8, 'labels' (V,) int32.)");
  io.def("write_ply", &write_ply, py::arg("path"), py::arg("mesh"), py::arg("binary") = true,
         R"(Writes a PLY mesh or point cloud.

Parameters
----------
path : str, bytes or os.PathLike
    A new file or a regular file (not a folder, FIFO or device).
mesh : dict, tuple or (N, 3) array_like
    A dict as read_ply returns, a tuple (V, F[, colours]) as Avatar.mesh returns, or (N, 3) points.
    Vertices and normals (V, 3) finite real numbers (any float or int dtype, any layout), faces
    (F, 3) integers in 0..V-1, colours (V, 3) uint8 0..255 or floats 0..1, labels (V,) int32-range
    integers.
binary : bool
    Binary little-endian PLY; False writes ASCII.)");
}

}  // namespace spa::python
