#pragma once
// Python <-> C++ conversions shared by the binding files: checked numpy
// arrays in, numpy arrays out, Python data to YAML text, JSON text to Python.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pneuma::py_bind {

namespace py = pybind11;

/// A float64 vector of exactly n finite entries; ValueError/TypeError naming `what` otherwise.
Eigen::VectorXd ToVector(py::handle obj, const std::string& what, int n);
/// A float64 matrix of exactly rows x cols finite entries, one row per node
/// (for cols == 1 a 1-D array of length rows is accepted too).
std::vector<Eigen::VectorXd> ToRows(py::handle obj, const std::string& what, int rows, int cols);

py::array_t<double> VectorToArray(const Eigen::VectorXd& v);
py::array_t<double> MatrixToArray(const Eigen::MatrixXd& m);
/// rows[k] of equal length -> a (rows, cols) array.
py::array_t<double> RowsToArray(const std::vector<Eigen::VectorXd>& rows, int cols);

/// Python data (dict, list, str, int, float, bool, None, numpy scalars and
/// arrays) as YAML text in the problem-file conventions: strings double-quoted
/// (so a string is never read as a number), floats with a decimal point or
/// exponent (so 100.0 is never read as an integer), NaN/inf as .nan/.inf
/// (which the loaders reject by name). TypeError naming the dotted key for
/// anything else. `root` names the argument in messages.
std::string ToYaml(py::handle obj, const std::string& root);

/// JSON value -> Python object through the json module (the same objects json.loads gives).
py::object JsonToPython(const nlohmann::json& j);

}  // namespace pneuma::py_bind
