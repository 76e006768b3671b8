# The compiled engine (uneven._engine) is optional: without a C++ compiler the
# package installs without it and runs on the Python engine (uneven.engine says why).
cmake_minimum_required(VERSION 3.18)
project(uneven LANGUAGES NONE)

include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(WARNING "uneven: no C++ compiler found; the compiled engine is not built, uneven runs on the Python engine")
  return()
endif()
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# Eigen's headers come from the cmeel-eigen wheel (a build requirement)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX ERROR_QUIET)
string(REPLACE ":" ";" CMEEL_PREFIX "${CMEEL_PREFIX}")
list(APPEND CMAKE_PREFIX_PATH ${CMEEL_PREFIX})
find_package(Eigen3 3.4 CONFIG REQUIRED)

nanobind_add_module(_engine NB_STATIC cpp/bindings.cpp)
target_include_directories(_engine PRIVATE cpp)
target_link_libraries(_engine PRIVATE Eigen3::Eigen)
if(NOT MSVC)
  target_compile_options(_engine PRIVATE -O2 -fno-math-errno)
endif()
install(TARGETS _engine LIBRARY DESTINATION uneven/simulation)
