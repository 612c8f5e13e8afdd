"""Motion for PSO-type swarm search (sections 2 and 4, Algorithm 2 of the paper).

Pure modules (numpy only): :mod:`~swarm_pso_apf.pso` (Eq. 7), :mod:`~swarm_pso_apf.apf`
(Eq. 19), :mod:`~swarm_pso_apf.control` (Eq. 3-9), :mod:`~swarm_pso_apf.motion` (Algorithm 2
for all robots at once), and what every package shares: :mod:`~swarm_pso_apf.geometry` (Table 1,
angles, quaternions) and :mod:`~swarm_pso_apf.keyed_random`. The ROS layer is
:mod:`swarm_pso_apf.ros` (the ``controller`` node and the ``robot`` executable).
"""
