"""
The topic names rpm_ros's nodes speak on, each in one place.

Per radar, under ``/<radar>/``: the raw frames and their chirp configuration (ingest), the frame
headers alone (ingest, for the pose node), the chirp poses (pose), the SAR updates (SAR). The
map topics are the occupancy node's, the picture the SAR node's; the odometry is FAST-LIO's.
"""

ADC_TOPIC = 'adc_raw'  # sensor_msgs/Image: a frame's int16 I/Q samples
CONFIG_TOPIC = 'chirp_config'  # std_msgs/String (JSON): the chirp profile and chips, latched
INFO_TOPIC = 'frame_info'  # std_msgs/Header: the frame's header alone, for the pose node
POSES_TOPIC = 'chirp_poses'  # sensor_msgs/PointCloud2: world_T_radar at every chirp
UPDATE_TOPIC = 'sar_update'  # sensor_msgs/PointCloud2: every cell a frame touched, new totals
SAR_IMAGE_TOPIC = 'sar_image'  # sensor_msgs/Image: the SAR amplitude for RViz
MAP_TOPIC = 'map'  # nav_msgs/OccupancyGrid, latched
MAP_METADATA_TOPIC = 'map_metadata'  # nav_msgs/MapMetaData, latched
MAP_UPDATES_TOPIC = 'map_updates'  # map_msgs/OccupancyGridUpdate, where map_msgs is installed
DEFAULT_ODOMETRY_TOPIC = '/Odometry'  # nav_msgs/Odometry, FAST-LIO's
