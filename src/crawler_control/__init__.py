"""Pure control core (no rclpy) and the thin rclpy nodes around it."""
