"""Motion for PSO-type swarm search (sections 2 and 4, Algorithm 2 of the paper).

Pure modules (numpy only): :mod:`keyed_random`, :mod:`pso`, :mod:`apf`, :mod:`control`,
:mod:`behaviours`; the rclpy node is :mod:`swarm_pso_apf.ros.controller_node`.
"""
