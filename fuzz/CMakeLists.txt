# libFuzzer targets (configured only with -DDYNACC_FUZZ=ON and clang): one
# program per fuzz/fuzz_*.c, each linking the library built with coverage
# feedback and ASan + UBSan. scripts/fuzz.sh builds and runs them; the seed
# corpora are fuzz/corpus/<name without fuzz_>/ (docs/fuzzing.md).
file(GLOB FUZZ_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.c)
foreach(src IN LISTS FUZZ_SRC)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE dynacc)
endforeach()
