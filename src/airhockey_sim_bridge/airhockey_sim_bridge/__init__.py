"""airhockey_sim_bridge: see package.xml for its role."""
