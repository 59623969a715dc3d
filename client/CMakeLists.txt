set(CHUTE_CLIENT_SOURCES main.cpp progress_bar.cpp run_output.cpp)
foreach(area results remote checkpoint campaign)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)  # appends to CHUTE_CLIENT_SOURCES
  endif()
endforeach()
add_executable(chute ${CHUTE_CLIENT_SOURCES})
target_link_libraries(chute PRIVATE chute::core)
