# Consumes an installed libconsim through its CMake package (scripts/install.sh):
#   cmake -S examples_c/cmake -B build -DCMAKE_PREFIX_PATH=<prefix> && cmake --build build
# builds main.cpp twice, against the static and the shared library; scripts/check-packaging.sh
# runs both.
cmake_minimum_required(VERSION 3.16)
project(consim_cmake_example LANGUAGES CXX)

find_package(consim 0.1 CONFIG REQUIRED)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra -Werror -pedantic -Wold-style-cast -Wconversion)
endif()
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wuseless-cast)
endif()

add_executable(main_static main.cpp)
target_link_libraries(main_static PRIVATE consim::static)

add_executable(main_shared main.cpp)
target_link_libraries(main_shared PRIVATE consim::shared)
