# ctest driver: configure tests/subproject (an engine with lmm inside, -fno-exceptions -fno-rtti,
# Debug), build it and run its program on MODEL.
cmake_minimum_required(VERSION 3.22)
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} -S ${LMM_SOURCE}/tests/subproject -B ${WORK} -DLMM_SOURCE=${LMM_SOURCE}
                        -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS=-fno-exceptions -fno-rtti" -DLMM_NO_EXCEPTIONS=ON
                        -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_C_COMPILER=${C_COMPILER}
                RESULT_VARIABLE r OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(r)
  message(FATAL_ERROR "configuring the engine with lmm as a subproject failed:\n${out}\n${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK} --parallel 2 RESULT_VARIABLE r OUTPUT_VARIABLE out
                ERROR_VARIABLE err)
if(r)
  message(FATAL_ERROR "building lmm without exceptions and RTTI, as a subproject, failed:\n${out}\n${err}")
endif()
execute_process(COMMAND ${WORK}/engine ${MODEL} RESULT_VARIABLE r OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(r)
  message(FATAL_ERROR "the engine failed:\n${out}\n${err}")
endif()
message(STATUS "${out}")
