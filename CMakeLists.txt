# ctc.engines._kernel: the compiled closed loop (see ctc/engines/_kernel.cpp), built by pip through scikit-build-core.
#
# It compiles against the headers and libraries that the `pin` wheels ship under
# site-packages/cmeel.prefix (Pinocchio, eigenpy, boost.python; Eigen from `cmeel-eigen`),
# found through `python -m cmeel cmake`, so that it receives the very pin.Model objects of the
# Python side. One translation unit: ~70 s and ~3 GB of memory with gcc 12.
cmake_minimum_required(VERSION 3.18)
project(ctc_kernel LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
# eigenpy's CMake config looks for Python3: make it find the same interpreter.
set(Python3_EXECUTABLE "${Python_EXECUTABLE}")

execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE CMEEL_PREFIXES
  OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE CMEEL_RESULT)
if(NOT CMEEL_RESULT EQUAL 0 OR CMEEL_PREFIXES STREQUAL "")
  message(FATAL_ERROR "ctc kernel: `python -m cmeel cmake` found no cmeel prefix; the build needs `pin` and `cmeel-eigen`")
endif()
string(REPLACE ":" ";" CMEEL_PREFIXES "${CMEEL_PREFIXES}")
list(PREPEND CMAKE_PREFIX_PATH ${CMEEL_PREFIXES})
message(STATUS "ctc kernel: cmeel prefixes ${CMEEL_PREFIXES}")

find_package(pinocchio 4.1 REQUIRED CONFIG)
find_package(eigenpy REQUIRED CONFIG)

Python_add_library(_kernel MODULE WITH_SOABI ctc/engines/_kernel.cpp)
# pinocchio_default brings its compile definitions (BOOST_MPL_LIMIT_*, PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION...);
# eigenpy brings Boost::python311 and numpy's include directory.
target_link_libraries(_kernel PRIVATE pinocchio::pinocchio_default eigenpy::eigenpy Python::NumPy)
# Installed as site-packages/ctc/engines/_kernel*.so beside site-packages/cmeel.prefix/lib. `import pinocchio`
# (done first by ctc/engines/kernel.py) has loaded these libraries already; the rpath is the second line of defence.
set_target_properties(_kernel PROPERTIES INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib")

install(TARGETS _kernel LIBRARY DESTINATION ctc/engines)
# The paper's arm ships inside the package too, for installs without the repository (pip install .).
install(FILES robots/two_link.urdf DESTINATION ctc/robots)
