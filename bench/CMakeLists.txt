# Every bench/bench_*.c is one benchmark program (run by hand; results in bench/README.md).
file(GLOB BENCH_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.c)
foreach(src IN LISTS BENCH_SRC)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dynacc)
endforeach()
