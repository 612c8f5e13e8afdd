"""Signal fusion for PSO-type swarm search (section 3.2 and Algorithm 1 of the paper).

The pure model is :mod:`swarm_fusion.fusion` (numpy only); :mod:`swarm_fusion.errors` holds the
error base class of all three packages. The ROS layer is :mod:`swarm_fusion.ros`: the
``fusion`` node, and the node helpers and QoS profiles every package's nodes use.
"""
