cmake_minimum_required(VERSION 3.18)
project(ocp_pinbridge LANGUAGES CXX)

# ocp._pinbridge: Pinocchio's algorithms instantiated with casadi::SX (see src/pinbridge.hpp),
# compiled against the C++ headers and libraries shipped in the pinned `casadi`, `pin` and
# `libpinocchio` wheels.  Their CMake configs are located by asking the Python interpreter that
# scikit-build-core runs, so `pip install .` needs no extra shell step.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

function(ocp_python_query out code)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c "${code}"
    OUTPUT_VARIABLE value OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE status ERROR_VARIABLE err)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "ocp: '${Python_EXECUTABLE} -c ${code}' failed: ${err}")
  endif()
  set(${out} "${value}" PARENT_SCOPE)
endfunction()

# `python -m cmeel cmake` prints the cmeel prefix (Pinocchio, Eigen, Boost, urdfdom, coal).
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE cmeel_status ERROR_QUIET)
if(NOT cmeel_status EQUAL 0 OR CMEEL_PREFIX STREQUAL "")
  message(FATAL_ERROR "ocp: `${Python_EXECUTABLE} -m cmeel cmake` failed; install the build "
                      "requirements (pin[build], libpinocchio[build]) first")
endif()
ocp_python_query(CASADI_DIR
  "import importlib.util, os; print(os.path.dirname(importlib.util.find_spec('casadi').origin))")
ocp_python_query(NANOBIND_DIR "import nanobind; print(nanobind.cmake_dir())")
list(PREPEND CMAKE_PREFIX_PATH "${CMEEL_PREFIX}" "${CASADI_DIR}" "${NANOBIND_DIR}")

find_package(casadi CONFIG REQUIRED)
find_package(pinocchio CONFIG REQUIRED)
find_package(nanobind CONFIG REQUIRED)
message(STATUS "ocp: casadi ${casadi_VERSION} from ${CASADI_DIR}")
message(STATUS "ocp: pinocchio ${pinocchio_VERSION} from ${CMEEL_PREFIX}")

# One translation unit per SX algorithm group, so that the slow template instantiations build
# in parallel.  -O1 is the measured sweet spot: the SX code only runs once per model to record
# the expression graph, and -O2 costs compile time for nothing.
set(OCP_SX_SOURCES src/model.cpp src/kinematics.cpp src/rnea.cpp src/dynamics.cpp)
nanobind_add_module(_pinbridge NB_STATIC src/module.cpp ${OCP_SX_SOURCES} src/ik_kernel.cpp)
# pinocchio_parsers brings pinocchio_default and the headers; the umbrella pinocchio::pinocchio
# would add OpenMP (-fopenmp, libgomp) for the parallel algorithms, which are not used here.
target_link_libraries(_pinbridge PRIVATE casadi::casadi pinocchio::pinocchio_parsers)
# Pinocchio's model and data code asks boost::get whether a joint is a mimic joint; with the
# bridge's joint collection (no mimic joint) that question must compile and answer "no".
target_compile_definitions(_pinbridge PRIVATE BOOST_VARIANT_USE_RELAXED_GET_BY_DEFAULT)
set_source_files_properties(${OCP_SX_SOURCES} src/module.cpp PROPERTIES COMPILE_OPTIONS "-O1")
# The arm kernel (src/ik_kernel.cpp) runs per sample: -O2.  It uses proxsuite's header-only
# dense QP from the `proxsuite` wheel, which installs its headers in the same cmeel prefix; its
# CMake config is not used because it asks for cereal (serialization only), which no wheel ships.
find_path(PROXSUITE_INCLUDE_DIR proxsuite/proxqp/dense/dense.hpp
  HINTS "${CMEEL_PREFIX}/include" NO_DEFAULT_PATH REQUIRED)
message(STATUS "ocp: proxsuite headers from ${PROXSUITE_INCLUDE_DIR}")
target_include_directories(_pinbridge PRIVATE "${PROXSUITE_INCLUDE_DIR}")
set_source_files_properties(src/ik_kernel.cpp PROPERTIES COMPILE_OPTIONS "-O2")

# Find libcasadi and libpinocchio_* next to the installed extension (site-packages/ocp/), so the
# module loads without importing casadi or pinocchio first.
set_target_properties(_pinbridge PROPERTIES
  INSTALL_RPATH "$ORIGIN/../casadi;$ORIGIN/../cmeel.prefix/lib"
  BUILD_WITH_INSTALL_RPATH OFF)
install(TARGETS _pinbridge LIBRARY DESTINATION ocp)
