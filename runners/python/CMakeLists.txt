# The Python package `pneuma`: the pybind11 extension _pneuma over the C++
# libraries plus the pure-Python files of pneuma/, assembled in
# build/python/pneuma/ (so PYTHONPATH=build/python works) and installed to
# <prefix>/${PNEUMA_PYTHON_INSTALL_DIR}/pneuma.
pneuma_require(pybind11_FOUND pybind11-dev "pybind11 for PNEUMA_PYTHON")
pneuma_require(Python3_Development_FOUND python3-dev "the Python 3 headers for PNEUMA_PYTHON")

set(package_dir ${PROJECT_BINARY_DIR}/python/pneuma)
file(GLOB binding_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cc)
# NO_EXTRAS: no LTO (it would double the link time on 2 cores) and no strip.
pybind11_add_module(pneuma_python MODULE NO_EXTRAS ${binding_sources})
set_target_properties(pneuma_python PROPERTIES OUTPUT_NAME _pneuma LIBRARY_OUTPUT_DIRECTORY ${package_dir})
target_link_libraries(pneuma_python PRIVATE pneuma_studies pneuma_control pneuma_solvers pneuma_problems pneuma_sim
  fmt::fmt yaml-cpp)
pneuma_warnings(pneuma_python)

# The package's pure-Python files beside the extension, recopied when they change.
file(GLOB package_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pneuma/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/pneuma/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/pneuma/py.typed)
set(copied_files "")
foreach(f IN LISTS package_files)
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${package_dir}/${n} COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${package_dir}/${n}
                     DEPENDS ${f} COMMENT "python package: ${n}")
  list(APPEND copied_files ${package_dir}/${n})
endforeach()
add_custom_target(pneuma_python_files ALL DEPENDS ${copied_files})
add_dependencies(pneuma_python pneuma_python_files)

# Install: the Debian python's site directory relative to its prefix
# (/usr/local/lib/python3.11/dist-packages -> lib/python3.11/dist-packages),
# so the default prefix /usr/local puts the package on /usr/bin/python3's path.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                OUTPUT_VARIABLE python_site OUTPUT_STRIP_TRAILING_WHITESPACE)
if(python_site MATCHES "^/usr/local/(.+)$")
  set(default_install_dir ${CMAKE_MATCH_1})
else()
  set(default_install_dir ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages)
endif()
set(PNEUMA_PYTHON_INSTALL_DIR ${default_install_dir} CACHE STRING "Where the package pneuma goes, relative to the prefix")
# From <prefix>/<install dir>/pneuma back to <prefix>/<libdir>, where the libraries go.
file(RELATIVE_PATH to_libdir /p/${PNEUMA_PYTHON_INSTALL_DIR}/pneuma /p/${CMAKE_INSTALL_LIBDIR})
set_target_properties(pneuma_python PROPERTIES INSTALL_RPATH "$ORIGIN/${to_libdir}")
install(TARGETS pneuma_python LIBRARY DESTINATION ${PNEUMA_PYTHON_INSTALL_DIR}/pneuma)
install(FILES ${package_files} DESTINATION ${PNEUMA_PYTHON_INSTALL_DIR}/pneuma)
