"""The ROS 2 half: messages and their bytes, query evaluation, the node and the client."""
