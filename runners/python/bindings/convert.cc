#include "convert.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <stdexcept>

namespace pneuma::py_bind {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string TypeName(py::handle obj) { return py::str(py::type::handle_of(obj).attr("__name__")); }

Array ToArray(py::handle obj, const std::string& what) {
  Array a = Array::ensure(obj);
  if (!a) throw py::type_error(fmt::format("{}: expected an array of numbers, got {}", what, TypeName(obj)));
  return a;
}

void CheckFinite(const double* data, py::ssize_t n, const std::string& what) {
  for (py::ssize_t i = 0; i < n; ++i)
    if (!std::isfinite(data[i]))
      throw py::value_error(fmt::format("{}: expected finite numbers, got {} at flat index {}", what, data[i], i));
}

std::string ShapeText(const Array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) s += fmt::format("{}{}", d ? ", " : "", a.shape(d));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// Problem files nest three levels deep; far deeper data is a mistake (and
// would recurse without bound).
constexpr int kMaxYamlDepth = 32;

std::string Dotted(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

void Emit(YAML::Emitter& out, py::handle obj, const std::string& path, int depth) {
  const std::string where = path.empty() ? "(top level)" : path;
  if (depth > kMaxYamlDepth) throw py::value_error(fmt::format("{}: nested more than {} levels", where, kMaxYamlDepth));
  // numpy scalars and arrays become their Python equivalents first.
  if (py::hasattr(obj, "dtype") && py::hasattr(obj, "tolist")) {
    Emit(out, obj.attr("tolist")(), path, depth);
    return;
  }
  if (obj.is_none()) {
    out << YAML::Null;
  } else if (py::isinstance<py::bool_>(obj)) {
    out << (obj.cast<bool>() ? "true" : "false");
  } else if (py::isinstance<py::int_>(obj)) {
    out << std::string(py::str(obj));
  } else if (py::isinstance<py::float_>(obj)) {
    const double v = obj.cast<double>();
    // repr keeps the decimal point (100.0), so an integer key still rejects a float.
    if (std::isnan(v)) out << ".nan";
    else if (std::isinf(v)) out << (v > 0 ? ".inf" : "-.inf");
    else out << std::string(py::repr(obj));
  } else if (py::isinstance<py::str>(obj)) {
    out << YAML::DoubleQuoted << obj.cast<std::string>();
  } else if (py::isinstance<py::dict>(obj)) {
    out << YAML::BeginMap;
    for (auto item : obj.cast<py::dict>()) {
      if (!py::isinstance<py::str>(item.first))
        throw py::type_error(fmt::format("{}: expected string keys, got the {} key {}", where, TypeName(item.first),
                                         std::string(py::repr(item.first))));
      const std::string key = item.first.cast<std::string>();
      out << YAML::Key << YAML::DoubleQuoted << key << YAML::Value;
      Emit(out, item.second, Dotted(path, key), depth + 1);
    }
    out << YAML::EndMap;
  } else if (py::isinstance<py::list>(obj) || py::isinstance<py::tuple>(obj)) {
    out << YAML::BeginSeq;
    size_t i = 0;
    for (auto item : obj) Emit(out, item, fmt::format("{}[{}]", path, i++), depth + 1);
    out << YAML::EndSeq;
  } else {
    throw py::type_error(fmt::format("{}: expected a dict, list, str, int, float, bool or None, got {}", where,
                                     TypeName(obj)));
  }
}

}  // namespace

Eigen::VectorXd ToVector(py::handle obj, const std::string& what, int n) {
  const Array a = ToArray(obj, what);
  if (a.ndim() != 1 || a.shape(0) != n)
    throw py::value_error(fmt::format("{}: expected shape ({},), got {}", what, n, ShapeText(a)));
  CheckFinite(a.data(), a.size(), what);
  return Eigen::Map<const Eigen::VectorXd>(a.data(), n);
}

std::vector<Eigen::VectorXd> ToRows(py::handle obj, const std::string& what, int rows, int cols) {
  const Array a = ToArray(obj, what);
  const bool ok = (a.ndim() == 2 && a.shape(0) == rows && a.shape(1) == cols) ||
                  (cols == 1 && a.ndim() == 1 && a.shape(0) == rows);
  if (!ok) throw py::value_error(fmt::format("{}: expected shape ({}, {}), got {}", what, rows, cols, ShapeText(a)));
  CheckFinite(a.data(), a.size(), what);
  std::vector<Eigen::VectorXd> out(rows);
  for (int k = 0; k < rows; ++k) out[k] = Eigen::Map<const Eigen::VectorXd>(a.data() + static_cast<size_t>(k) * cols, cols);
  return out;
}

py::array_t<double> VectorToArray(const Eigen::VectorXd& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

py::array_t<double> MatrixToArray(const Eigen::MatrixXd& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  auto r = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) r(i, j) = m(i, j);
  return a;
}

py::array_t<double> RowsToArray(const std::vector<Eigen::VectorXd>& rows, int cols) {
  py::array_t<double> a({static_cast<py::ssize_t>(rows.size()), static_cast<py::ssize_t>(cols)});
  auto r = a.mutable_unchecked<2>();
  for (size_t k = 0; k < rows.size(); ++k)
    for (int j = 0; j < cols; ++j) r(static_cast<py::ssize_t>(k), j) = rows[k][j];
  return a;
}

std::string ToYaml(py::handle obj, const std::string& root) {
  YAML::Emitter out;
  try {
    Emit(out, obj, "", 0);
  } catch (py::error_already_set&) {
    throw;
  } catch (const py::builtin_exception& e) {
    // Name the argument the key path belongs to.
    const std::string msg = fmt::format("{}: {}", root, e.what());
    if (dynamic_cast<const py::type_error*>(&e)) throw py::type_error(msg);
    throw py::value_error(msg);
  }
  if (!out.good()) throw std::runtime_error(fmt::format("{}: cannot write it as YAML: {}", root, out.GetLastError()));
  return out.c_str();
}

py::object JsonToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

}  // namespace pneuma::py_bind
