# The f_c search. jamflow_search_design: the adaptive design over forces and fresh seeds (pure;
# no store, no HTTP), which a sweep request's options name. jamflow_search: the f50 search's state
# from a sweep's jobs and the driver thread that submits every next round to the store.
add_library(jamflow_search_design STATIC
  src/f50_design.cpp
)
target_include_directories(jamflow_search_design PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jamflow_search_design PUBLIC jamflow_analysis)

add_library(jamflow_search STATIC
  src/f50_search.cpp
  src/search_driver.cpp
)
target_include_directories(jamflow_search PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jamflow_search
  PUBLIC jamflow_search_design jamflow_sweep jamflow_store jamflow_analysis nlohmann_json::nlohmann_json
         Threads::Threads
  PRIVATE jamflow_kernel jamflow_common)
