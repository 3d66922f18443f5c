# The fuzz harness (fuzz_model.cpp). Every test build replays the seed corpus (seeds.py) and the
# regressions through it (fuzz_replay); with LMM_FUZZ (clang), ./run fuzz builds the libFuzzer
# binary fuzz_model and runs it.
set(LMM_FUZZ_SEEDS ${CMAKE_BINARY_DIR}/fuzz-seeds)

add_executable(fuzz_replay fuzz_model.cpp replay_main.cpp)
target_link_libraries(fuzz_replay PRIVATE lmm::internal)
lmm_warnings(fuzz_replay)

add_test(NAME fuzz_seeds COMMAND ${LMM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/seeds.py ${LMM_FUZZ_SEEDS})
set_tests_properties(fuzz_seeds PROPERTIES
  FIXTURES_SETUP fuzz_seeds
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/train;LMM_FBS_PY=${LMM_GENERATED_DIR}/python;OPENBLAS_NUM_THREADS=1")
add_test(NAME fuzz_replay
         COMMAND fuzz_replay --must-load ${LMM_FUZZ_SEEDS} --may-fail ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
set_tests_properties(fuzz_replay PROPERTIES FIXTURES_REQUIRED fuzz_seeds)

if(LMM_FUZZ)
  add_executable(fuzz_model fuzz_model.cpp)
  target_compile_options(fuzz_model PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_model PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_model PRIVATE lmm::internal)
  lmm_warnings(fuzz_model)
endif()
