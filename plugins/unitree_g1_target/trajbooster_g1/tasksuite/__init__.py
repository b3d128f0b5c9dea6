"""The G1 physics task suite: scenes with colliding supports and objects, a scripted demonstrator executed
through the hierarchical controller, and closed-loop rollouts of trained policies (component ``g1_tasks``)."""
