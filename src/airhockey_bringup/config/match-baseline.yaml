description: the full stack with the scripted baseline policy on both arms (needs no checkpoint)
nodes:
  - name: sim_bridge
    package: airhockey_sim_bridge
    executable: sim_bridge
    ready_topic: /clock
  - name: ik_node
    package: airhockey_ik
    executable: ik_node
    per_arm: true
    params: {arm: "{arm}", use_sim_time: true}
    ready_topic: "/{arm}/joint_command"
  - name: policy_node
    package: airhockey_policy
    executable: policy_node
    per_arm: true
    params: {arm: "{arm}", use_sim_time: true, policy: baseline}
    ready_topic: "/{arm}/mallet_target"
