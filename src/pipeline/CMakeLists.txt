# Sources of the pipeline area (animate, compose, evaluate: the verbs' engines).
target_sources(spa_core PRIVATE
)
