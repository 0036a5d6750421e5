# The f_c search as a library: the adaptive design over forces and fresh seeds (pure; no store,
# no HTTP). The server's driver asks it for each round.
add_library(jamflow_search STATIC
  src/f50_design.cpp
)
target_include_directories(jamflow_search PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jamflow_search PUBLIC jamflow_analysis)
