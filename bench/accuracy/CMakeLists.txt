# Run time against error (issue 7): the bench-only driver; bench/accuracy/accuracy.py runs it.
add_executable(accuracy_driver accuracy_driver.cpp)
target_link_libraries(accuracy_driver PRIVATE jamflow_kernel)
