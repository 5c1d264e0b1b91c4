# Tests of the pipeline area (animate, compose, evaluate, export; they drive the CLI verbs too).
spa_add_test(test_pipeline test_pipeline.cpp test_foreign_model.cpp ../export/gltf_eval.cpp ../export/web_fixture.cpp LIBS spa_cli)
