# A small writer of .lmm files and whole-file helpers (read, write through a temporary), shared by the tool and the tests.
add_library(lmm_writer STATIC model_writer.cpp files.cpp)
add_dependencies(lmm_writer lmm_schema_cpp)
target_include_directories(lmm_writer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(lmm_writer SYSTEM PRIVATE ${LMM_GENERATED_DIR})
target_link_libraries(lmm_writer PUBLIC lmm::internal PRIVATE lmm_flatbuffers)
lmm_warnings(lmm_writer)

# The figures the tool and the benchmarks report (bytes, compression ratio, percentiles).
add_library(lmm_measure STATIC measure.cpp)
target_include_directories(lmm_measure PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lmm_measure PUBLIC lmm::internal)
lmm_warnings(lmm_measure)

add_executable(lmm_tool lmm_main.cpp info.cpp compare.cpp eval.cpp decompress_bvh.cpp bvh_write.cpp json_read.cpp play.cpp
  import_holden.cpp)
set_target_properties(lmm_tool PROPERTIES OUTPUT_NAME lmm)
target_link_libraries(lmm_tool PRIVATE lmm::internal lmm_writer lmm_measure)
if(WIN32)
  target_link_libraries(lmm_tool PRIVATE shell32)  # CommandLineToArgvW: the arguments in UTF-16
endif()
# import-holden maps the reference's near-zero stds onto the loader's bounds (lib/format/bounds.h).
target_include_directories(lmm_tool PRIVATE ${PROJECT_SOURCE_DIR}/lib)
lmm_warnings(lmm_tool)
install(TARGETS lmm_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
