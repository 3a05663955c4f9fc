# A program outside the dynacc tree, built against an installed dynacc
# (tests/cli_install.sh): find_package(dynacc) and the target dynacc::dynacc.
# C and CXX: the library holds the C++ Ceres shim (docs/install.md).
cmake_minimum_required(VERSION 3.25)
project(dynacc_consumer LANGUAGES C CXX)
set(CMAKE_C_STANDARD 11)
find_package(dynacc 0.1 REQUIRED)
add_executable(consumer main.c)
target_compile_options(consumer PRIVATE -Wall -Wextra)
target_link_libraries(consumer PRIVATE dynacc::dynacc)
