"""airhockey_bringup: shared interfaces (names, QoS) and the node-by-node launcher."""
