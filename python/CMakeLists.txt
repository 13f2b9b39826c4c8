# The Python module `cranelab` (docs/python.md): the pybind11 extension cranelab._cranelab plus the
# pure-Python package python/cranelab/, laid out as <build>/python/cranelab/ so that
# PYTHONPATH=<build>/python imports it, and installed by `cmake --install <build> --component python`.

# Debian's interpreter (the one with numpy and pytest), not whichever python3 comes first on PATH.
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the module is built for")
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

# The extension is a shared object, so the static library linked into it must be position independent.
set_target_properties(cranelab PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Docstrings: the comment blocks above the declarations listed in docstrings.spec, extracted from
# include/cranelab/ at build time. A listed declaration that is missing, ambiguous or undocumented
# fails the build.
set(CRANELAB_DOC_SPEC ${CMAKE_CURRENT_SOURCE_DIR}/docstrings.spec)
set(CRANELAB_DOC_SCRIPT ${PROJECT_SOURCE_DIR}/scripts/extract_docstrings.py)
set(CRANELAB_DOC_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/cranelab_python/docstrings.h)
file(GLOB_RECURSE CRANELAB_PUBLIC_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/cranelab/*.h)
add_custom_command(
  OUTPUT ${CRANELAB_DOC_HEADER}
  COMMAND ${Python_EXECUTABLE} ${CRANELAB_DOC_SCRIPT} --spec ${CRANELAB_DOC_SPEC}
          --include-dir ${PROJECT_SOURCE_DIR}/include/cranelab --output ${CRANELAB_DOC_HEADER}
  DEPENDS ${CRANELAB_DOC_SCRIPT} ${CRANELAB_DOC_SPEC} ${CRANELAB_PUBLIC_HEADERS}
  COMMENT "Extracting the Python docstrings from include/cranelab/"
  VERBATIM)

# The extension, written into <build>/python/cranelab/ next to the package's Python files.
file(GLOB CRANELAB_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(_cranelab MODULE NO_EXTRAS ${CRANELAB_BINDING_SOURCES} ${CRANELAB_DOC_HEADER})
target_include_directories(_cranelab PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(_cranelab PRIVATE cranelab fmt::fmt)
target_compile_options(_cranelab PRIVATE -Wall -Wextra -Wpedantic -Wno-maybe-uninitialized)
# Export PyInit only, not the symbols of the static library linked in.
target_link_options(_cranelab PRIVATE -Wl,--exclude-libs,ALL)
set(CRANELAB_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/cranelab)
set_target_properties(_cranelab PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CRANELAB_PACKAGE_DIR})

# The package's Python files, copied at build time (so edits need no reconfigure).
file(GLOB CRANELAB_PACKAGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cranelab/*.py)
set(CRANELAB_PACKAGE_COPIES)
foreach(source ${CRANELAB_PACKAGE_SOURCES})
  get_filename_component(file_name ${source} NAME)
  add_custom_command(
    OUTPUT ${CRANELAB_PACKAGE_DIR}/${file_name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${CRANELAB_PACKAGE_DIR}/${file_name}
    DEPENDS ${source}
    VERBATIM)
  list(APPEND CRANELAB_PACKAGE_COPIES ${CRANELAB_PACKAGE_DIR}/${file_name})
endforeach()
add_custom_target(cranelab_python_package ALL DEPENDS ${CRANELAB_PACKAGE_COPIES})
add_dependencies(_cranelab cranelab_python_package)

# `cmake --install <build> --component python`: into Debian's site directory for /usr/local
# (/usr/local/lib/python3.X/dist-packages, on /usr/bin/python3's sys.path), relative to
# CMAKE_INSTALL_PREFIX unless given as an absolute path.
set(CRANELAB_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where `cmake --install --component python` puts the package cranelab (relative: to CMAKE_INSTALL_PREFIX)")
install(TARGETS _cranelab LIBRARY DESTINATION ${CRANELAB_PYTHON_INSTALL_DIR}/cranelab COMPONENT python)
install(FILES ${CRANELAB_PACKAGE_SOURCES} DESTINATION ${CRANELAB_PYTHON_INSTALL_DIR}/cranelab COMPONENT python)

if(CRANELAB_BUILD_TESTS)
  # pytest on the build tree's package (tests/python/, docs/python.md); the CLI for the comparisons.
  if(IS_ABSOLUTE "${CRANELAB_PYTHON_INSTALL_DIR}")
    set(CRANELAB_PYTHON_INSTALL_PATH "${CRANELAB_PYTHON_INSTALL_DIR}")
  else()
    set(CRANELAB_PYTHON_INSTALL_PATH "${CMAKE_INSTALL_PREFIX}/${CRANELAB_PYTHON_INSTALL_DIR}")
  endif()
  add_test(NAME python_tests
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python_tests PROPERTIES
    TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1;CRANELAB_CLI=$<TARGET_FILE:cranelab_cli>;CRANELAB_BUILD_DIR=${PROJECT_BINARY_DIR};CRANELAB_SOURCE_DIR=${PROJECT_SOURCE_DIR};CRANELAB_PYTHON_INSTALL_PATH=${CRANELAB_PYTHON_INSTALL_PATH}")
endif()
