# The actor's computation (ScoreServer) in process, on checkpoints written by the policy library.
fdp_test(fdp_actor_score_server_test
  SOURCES score_server_test.cc
  DEPS fdp::actor fdp::graph_test_support)
