"""The ROS 2 layer of swarm_fusion: the fusion node, and the node helpers and QoS profiles every
package of the swarm shares (the lowest package that needs them)."""
