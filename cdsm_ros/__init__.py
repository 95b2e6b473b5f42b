"""cdsm_ros: thin rclpy nodes over cdsm_core (trajectory_publisher, high_level_controller,
low_level_controller, hardware_node), the bring-up, the recorder and the player."""
