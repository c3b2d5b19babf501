# The Python package `saa`: a pybind11 module (_saa) over the same runner, reports and
# avoiders the saa command calls, and the pure-Python layer in saa/. Built for Debian's python3,
# the interpreter that pybind11-dev, python3-numpy and python3-pytest are packaged for.
# From the build tree: PYTHONPATH=build/python python3 -c 'import saa'.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 REQUIRED CONFIG)

pybind11_add_module(saa_python MODULE module.cc python_avoider.cc)
set_target_properties(saa_python PROPERTIES OUTPUT_NAME _saa LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/saa)
target_include_directories(saa_python PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(saa_python PRIVATE saa::reports saa::runner saa::sampler saa::avoiders saa::engine Python::NumPy
  OpenMP::OpenMP_CXX saa_warnings)
# GCC 12 sees null dereferences in the standard library's code that pybind11 instantiates.
# (source options come after the warning set's).
set_source_files_properties(module.cc python_avoider.cc PROPERTIES COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-null-dereference>)
# The engine's symbols stay visible, so that avoider plugins loaded into Python resolve them
# as they do against the saa executable.
set_target_properties(saa_python PROPERTIES CXX_VISIBILITY_PRESET default)

# The pure-Python files beside the module, in the build tree as in the installed package.
set(SAA_PYTHON_FILES saa/__init__.py saa/_feed.py)
foreach(f ${SAA_PYTHON_FILES})
  configure_file(${f} ${CMAKE_CURRENT_BINARY_DIR}/${f} COPYONLY)
endforeach()

# Installed beside the CMake package, where Debian's python3 looks for site packages of the
# prefix (/usr/local/lib/python3.11/dist-packages for /usr/local).
set(SAA_PYTHON_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
  CACHE STRING "Where cmake --install puts the Python package saa (relative to the prefix)")
install(TARGETS saa_python LIBRARY DESTINATION ${SAA_PYTHON_INSTALL_DIR}/saa)
foreach(f ${SAA_PYTHON_FILES})
  install(FILES ${f} DESTINATION ${SAA_PYTHON_INSTALL_DIR}/saa)
endforeach()
