"""Signal fusion for PSO-type swarm search (section 3.2 and Algorithm 1 of the paper).

The pure model is :mod:`swarm_fusion.fusion` (numpy only); the rclpy node is
:mod:`swarm_fusion.ros.fusion_node`.
"""
