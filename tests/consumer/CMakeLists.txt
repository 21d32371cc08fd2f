# A project outside the toolkit that uses its installed CMake package
# (tests/consumer_package.sh builds it against an install tree).
cmake_minimum_required(VERSION 3.20)
project(asnde_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(asnde_audit 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE asnde::asnde)
# One layer alone links too (models: the checkpoint and the residual).
add_executable(consumer_models models_only.cpp)
target_link_libraries(consumer_models PRIVATE asnde::models)
