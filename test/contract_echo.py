"""Child process of test_contract_dds: echoes every contract topic back on ``echo/<topic>``."""

import rclpy
from rclpy.executors import ExternalShutdownException

from crawler_msgs_py import qos
from crawler_msgs_py.topics import TOPICS


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("contract_echo")
    keep = []
    for spec in TOPICS.values():
        pub = node.create_publisher(spec.msg_type, "echo/" + spec.name.lstrip("/"), qos.LATCHED)
        keep.append(pub)
        keep.append(node.create_subscription(spec.msg_type, spec.name, pub.publish, spec.qos))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:  # Ctrl-C shut the context down mid-take (see node_runtime.spin_node)
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
