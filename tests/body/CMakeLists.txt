# Tests of the 'body' area: spa_add_test(test_body file.cpp ...)
spa_add_test(test_body
  body_test_model.cpp
  test_params_io.cpp
  test_pose_distance.cpp
  test_smplx_files.cpp
  test_smplx_eigen.cpp
  test_smplx_forward.cpp
  test_smplx_load.cpp
  test_smplx_reference.cpp
)
