cmake_minimum_required(VERSION 3.16)
project(mrisph_consumer C)
# The install test also asks for other versions: a request for another ABI (0.2, 0.1) or a newer
# version than installed must be refused.
set(MRISPH_REQUEST 0.3 CACHE STRING "the mrisph version find_package asks for")
find_package(mrisph ${MRISPH_REQUEST} REQUIRED)
add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE mrisph::mrisph)
