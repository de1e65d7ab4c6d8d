"""rosbag2 bags in MCAP storage: write, record in the background, read, describe, recover."""
