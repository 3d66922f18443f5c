# The trainer's FlatBuffers Python module (lmm.fb), generated from the same schema as the C++
# reader; ./run points the trainer at it (LMM_FBS_PY), and lmm_train/fbs.py regenerates it on its
# own when run outside a build.
set(LMM_PYTHON_GENERATED ${LMM_GENERATED_DIR}/python)
add_custom_command(
  OUTPUT ${LMM_PYTHON_GENERATED}/lmm/fb/Model.py
  COMMAND ${LMM_FLATC} --python -o ${LMM_PYTHON_GENERATED} ${LMM_SCHEMA}
  DEPENDS ${LMM_SCHEMA}
  COMMENT "flatc: generating the Python reader/writer for schemas/lmm.fbs")
add_custom_target(lmm_schema_python ALL DEPENDS ${LMM_PYTHON_GENERATED}/lmm/fb/Model.py)
