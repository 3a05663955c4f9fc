cmake_minimum_required(VERSION 3.25)
# C for the library and the program; C++ only because Ceres (a C++ library) is
# linked through a shim, and the final link must then use the C++ driver.
project(dynacc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(DYNACC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DYNACC_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang: CMAKE_C_COMPILER=clang-14, CMAKE_CXX_COMPILER=clang++-14)" OFF)
add_compile_options(-Wall -Wextra)
# POSIX 2008 + XSI: clock_gettime, mkdtemp, M_PI under strict C11.
add_compile_definitions(_XOPEN_SOURCE=700)
if(DYNACC_SANITIZE)
  # A UBSan report halts the program (no recovery), so that it fails its test.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DYNACC_FUZZ AND NOT (CMAKE_C_COMPILER_ID STREQUAL "Clang" AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang"))
  message(FATAL_ERROR "DYNACC_FUZZ needs clang with libFuzzer: configure with "
                      "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 (Debian: clang-14 libclang-rt-14-dev)")
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(cJSON REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS C)
find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvodes)
find_package(Ceres 2.1 REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_library(CSV_LIB csv REQUIRED)
find_path(CSV_INCLUDE csv.h REQUIRED)

# Cases under cases/ are embedded in the library, so that the program runs
# with no files at all; the files stay the human-editable originals.
file(GLOB DYNACC_CASE_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cases/*.yaml ${CMAKE_SOURCE_DIR}/cases/*.json)
set(EMBED_C ${CMAKE_BINARY_DIR}/embedded_cases.c)
# A list would become several arguments: pass it "|"-separated (VERBATIM quotes it).
string(REPLACE ";" "|" DYNACC_CASE_FILES_ARG "${DYNACC_CASE_FILES}")
add_custom_command(
  OUTPUT ${EMBED_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${EMBED_C} "-DFILES=${DYNACC_CASE_FILES_ARG}"
          -P ${CMAKE_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${DYNACC_CASE_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding cases/*.yaml and *.json" VERBATIM)

file(GLOB DYNACC_LIB_SRC CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/util/*.c
  ${CMAKE_SOURCE_DIR}/sim/*.c
  ${CMAKE_SOURCE_DIR}/ce/*.c
  ${CMAKE_SOURCE_DIR}/eval/*.c
  ${CMAKE_SOURCE_DIR}/ident/*.c ${CMAKE_SOURCE_DIR}/ident/*.cc)
# libcsv has no CMake or pkg-config file: an imported target of this name is
# what the library links, and what the installed package config recreates.
add_library(dynacc::csv UNKNOWN IMPORTED)
set_target_properties(dynacc::csv PROPERTIES IMPORTED_LOCATION ${CSV_LIB})
add_library(dynacc STATIC ${DYNACC_LIB_SRC} ${EMBED_C})
add_library(dynacc::dynacc ALIAS dynacc)
target_include_directories(dynacc PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CSV_INCLUDE})
# Only CVODES, never CVODE beside it: they export the same symbols (deps.md).
target_link_libraries(dynacc PUBLIC PkgConfig::YAML cjson dynacc::csv SUNDIALS::cvodes Ceres::ceres PkgConfig::IPOPT
                      OpenMP::OpenMP_C m)
target_compile_definitions(dynacc PRIVATE DYNACC_VERSION="${PROJECT_VERSION}")
if(DYNACC_FUZZ)
  # Coverage feedback for libFuzzer and the sanitizers in the library; the
  # fuzz targets themselves add -fsanitize=fuzzer (fuzz/CMakeLists.txt).
  target_compile_options(dynacc PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  # Whatever else links the library (program, tests) then links the runtimes.
  target_link_options(dynacc INTERFACE -fsanitize=address,undefined)
endif()

file(GLOB DYNACC_CLI_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/*.c)
add_executable(dynacc_cli ${DYNACC_CLI_SRC})
set_target_properties(dynacc_cli PROPERTIES OUTPUT_NAME dynacc)
target_link_libraries(dynacc_cli PRIVATE dynacc PkgConfig::CAIRO)
target_compile_definitions(dynacc_cli PRIVATE DYNACC_VERSION="${PROJECT_VERSION}")

enable_testing()
add_subdirectory(tests)
add_subdirectory(bench)
if(DYNACC_FUZZ)
  add_subdirectory(fuzz)
endif()
include(cmake/install.cmake)

# Developer tools (e.g. the generator of the default S-piece curve data).
file(GLOB DYNACC_TOOL_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/*.c)
foreach(src IN LISTS DYNACC_TOOL_SRC)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dynacc)
endforeach()
