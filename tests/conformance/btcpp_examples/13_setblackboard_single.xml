<!-- BehaviorTree.CPP 4.8.2 tests/gtest_logger_zmq.cpp:10 — tickWhileRunning() SUCCESS; bb arg1 == "1" [modified: ID="MainTree" added to the unnamed BehaviorTree; main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
    <BehaviorTree ID="MainTree">
    <SetBlackboard output_key="arg1" value="1" />
    </BehaviorTree>
</root>
