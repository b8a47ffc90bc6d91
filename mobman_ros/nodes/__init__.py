"""ROS 2 nodes of mobman_ros: ``planner_node``, ``fake_robot_node`` and the recorder.

Importing this package sets ``OPENBLAS_NUM_THREADS=1`` unless the environment sets it: a
node's numpy work (the GA in the planner's worker thread) must not take the cores from
the executor threads (shared notes §5). It runs before the node modules import numpy.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
