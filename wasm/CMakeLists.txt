# The WebAssembly module (emscripten, toolchains/wasm32-emscripten.cmake) and its tests under node.
# A build makes one variant of the module: SIMD128 kernels (LMM_SIMD=AUTO: the "wasm" kernel path)
# or scalar only (LMM_SIMD=NONE: for engines without SIMD128, which refuse a module with any
# SIMD128 instruction in it). ./run cross wasm builds both into one folder, LMM_WASM_OUTPUT_DIR:
#   lmm.mjs                          the JS API (wasm/lmm.mjs), which loads one of
#   lmm_wasm_simd.mjs + .wasm        and
#   lmm_wasm_scalar.mjs + .wasm
# The folder holds nothing else: a page serves it as it is.
if(LMM_SIMD STREQUAL "NONE")
  set(LMM_WASM_VARIANT scalar)
else()
  set(LMM_WASM_VARIANT simd)
endif()
set(LMM_WASM_OUTPUT_DIR ${CMAKE_BINARY_DIR}/wasm CACHE PATH "Where the module's files go (lmm.mjs and lmm_wasm_*)")
set(LMM_WASM_DATA_DIR ${CMAKE_BINARY_DIR}/data CACHE PATH "The models the node tests read (tests/wasm/make_data.py)")
set(LMM_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy, torch and flatbuffers (the trainer's)")
find_program(LMM_NODE node NO_CMAKE_FIND_ROOT_PATH REQUIRED)

# The C API calls the module exports (with malloc and free, for the buffers lmm.mjs passes).
set(LMM_WASM_EXPORTS
    lmm_version lmm_format_version lmm_default_kernel_path lmm_error_name lmm_last_error_message
    lmm_model_load_memory lmm_model_load_memory_named lmm_model_free
    lmm_model_feature_size lmm_model_latent_size lmm_model_pose_size lmm_model_joint_count
    lmm_model_frame_count lmm_model_fps lmm_model_has_network lmm_model_joint
    lmm_workspace_create lmm_workspace_free
    lmm_decompress lmm_decompress_frame lmm_decompress_batch lmm_decompress_frames lmm_lookup_raw_frame
    lmm_evaluate_network lmm_step lmm_project lmm_decode_pose
    malloc free)
list(TRANSFORM LMM_WASM_EXPORTS PREPEND _)
list(JOIN LMM_WASM_EXPORTS "," LMM_WASM_EXPORT_LIST)

add_executable(lmm_wasm entry.c)
target_link_libraries(lmm_wasm PRIVATE lmm::lmm)
set_target_properties(lmm_wasm PROPERTIES OUTPUT_NAME lmm_wasm_${LMM_WASM_VARIANT} SUFFIX .mjs
                                          RUNTIME_OUTPUT_DIRECTORY ${LMM_WASM_OUTPUT_DIR}
                                          C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
lmm_c_warnings(lmm_wasm)
# An ES module with a factory (MODULARIZE) for browsers and node, growing memory, no file system
# (models come as bytes); on node it leaves the process's exit and rejections alone (a library).
target_link_options(lmm_wasm PRIVATE
  -sMODULARIZE=1 -sEXPORT_ES6=1 -sEXPORT_NAME=createLmmModule -sENVIRONMENT=web,node
  -sALLOW_MEMORY_GROWTH=1 -sFILESYSTEM=0 -sNODEJS_CATCH_EXIT=0 -sNODEJS_CATCH_REJECTION=0
  -sEXPORTED_FUNCTIONS=${LMM_WASM_EXPORT_LIST} -sEXPORTED_RUNTIME_METHODS=UTF8ToString
  "SHELL:--extern-pre-js ${CMAKE_CURRENT_SOURCE_DIR}/node_esm_shim.js")
set_property(TARGET lmm_wasm APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/node_esm_shim.js)

add_custom_command(OUTPUT ${LMM_WASM_OUTPUT_DIR}/lmm.mjs
                   COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/lmm.mjs ${LMM_WASM_OUTPUT_DIR}/lmm.mjs
                   DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lmm.mjs)
add_custom_target(lmm_wasm_js ALL DEPENDS ${LMM_WASM_OUTPUT_DIR}/lmm.mjs)

# C programs under node, with node's file system (NODERAWFS): the C API test as the native build
# runs it, and the time per pose (bench/pose_time.c, the same program natively).
function(lmm_wasm_node_program target source)
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE lmm::lmm)
  set_target_properties(${target} PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_link_options(${target} PRIVATE -sENVIRONMENT=node -sNODERAWFS=1 -sALLOW_MEMORY_GROWTH=1 -sEXIT_RUNTIME=1)
  lmm_c_warnings(${target})
endfunction()
lmm_wasm_node_program(lmm_wasm_test_c_api ${PROJECT_SOURCE_DIR}/tests/c/test_c_api.c)
target_compile_definitions(lmm_wasm_test_c_api PRIVATE LMM_TEST_NO_EXCEPTIONS)  # the library's LMM_NO_EXCEPTIONS
lmm_wasm_node_program(lmm_wasm_pose_time ${PROJECT_SOURCE_DIR}/bench/pose_time.c)

# The node tests' models, written by the trainer (as the native tests' fixtures are).
set(LMM_WASM_GOLDEN ${LMM_WASM_DATA_DIR}/golden)
add_test(NAME wasm_data COMMAND ${LMM_PYTHON} ${PROJECT_SOURCE_DIR}/tests/wasm/make_data.py ${LMM_WASM_DATA_DIR})
set(LMM_WASM_DATA_ENV PYTHONPATH=${PROJECT_SOURCE_DIR}/train LMM_FBS_PY=${LMM_GENERATED_DIR}/python
    OPENBLAS_NUM_THREADS=1)
set_tests_properties(wasm_data PROPERTIES FIXTURES_SETUP wasm_data ENVIRONMENT "${LMM_WASM_DATA_ENV}")
# The emulator (node) is put in front of the program by ctest.
add_test(NAME wasm_c_api COMMAND lmm_wasm_test_c_api ${LMM_WASM_DATA_DIR}/db.lmm
                                 ${LMM_WASM_GOLDEN}/int8_stepper_32_40_24_32.lmm
                                 ${LMM_WASM_GOLDEN}/int8_projector_27_36_20_28_34.lmm)
set_tests_properties(wasm_c_api PROPERTIES FIXTURES_REQUIRED wasm_data PASS_REGULAR_EXPRESSION "all checks passed")
# The JS API on this build's variant (tests/wasm/*.test.mjs, node's own test runner).
file(GLOB LMM_WASM_JS_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/wasm/*.test.mjs)
add_test(NAME wasm_js_${LMM_WASM_VARIANT} COMMAND ${LMM_NODE} --test ${LMM_WASM_JS_TESTS})
set(LMM_WASM_JS_ENV LMM_WASM_DIR=${LMM_WASM_OUTPUT_DIR} LMM_WASM_DATA=${LMM_WASM_DATA_DIR}
    LMM_WASM_VARIANT=${LMM_WASM_VARIANT})
set_tests_properties(wasm_js_${LMM_WASM_VARIANT} PROPERTIES FIXTURES_REQUIRED wasm_data
                     ENVIRONMENT "${LMM_WASM_JS_ENV}")
