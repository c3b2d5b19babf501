#pragma once

// Avoiders written in Python: a class with `name`, `reset()` and `command(input) -> velocity`,
// registered at run time through the same registration API as the built-ins and plugins
// (avoiders/avoider.h), so that campaigns fly it paired with them and the contract check runs
// on it. Each run gets its own instance (the class called with no arguments). Every call into
// Python takes the GIL for its duration: campaign threads fly their encounters in parallel and
// take turns only inside the Python calls.

#include <pybind11/pybind11.h>

#include <string>

#include "engine/avoidance.h"

namespace saa::python {

namespace py = pybind11;

/// The AvoiderInput as Python sees it: every field copied (so that a Python object may keep it
/// past the call), vectors and per-threat, per-track and per-beam quantities as NumPy arrays.
py::object InputToPython(const engine::AvoiderInput& in);

/// Registers `cls` as the avoider `cls.name` (summary: the first line of its docstring).
/// Throws engine::InputError when the class is not an avoider or the name is not free.
void RegisterPythonAvoider(const py::object& cls);

/// Binds saa._saa.AvoiderInput and its parts.
void BindAvoiderInput(py::module_& m);

}  // namespace saa::python
