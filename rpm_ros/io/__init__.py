"""Files and messages: rosbags, nav2_map_server maps, npz, run folders, raw-frame message layout."""
