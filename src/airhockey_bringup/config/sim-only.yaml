description: the simulation bridge alone (physics, /clock, sim services; no controllers)
nodes:
  - name: sim_bridge
    package: airhockey_sim_bridge
    executable: sim_bridge
    ready_topic: /clock
