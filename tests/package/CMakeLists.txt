# A program outside drape's tree that finds the installed package: what a user's CMake project does.
cmake_minimum_required(VERSION 3.25)
project(drape_package_user CXX)
find_package(drape REQUIRED)
add_executable(package_user package_user.cpp)
target_link_libraries(package_user PRIVATE drape::io drape::view drape::report)
if(TARGET drape::bullet)
  target_link_libraries(package_user PRIVATE drape::bullet)
endif()
