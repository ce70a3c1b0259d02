<!-- BehaviorTree.CPP 4.8.2 tests/gtest_preconditions.cpp:334 — C++ sets check=false: tickOnce() RUNNING; then check=true: tickOnce() still RUNNING (_skipIf not re-evaluated while RUNNING) [modified: ID="MainTree" added to the unnamed BehaviorTree; main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
<BehaviorTree ID="MainTree">
  <KeepRunningUntilFailure _skipIf="check == true">
    <AlwaysSuccess/>
  </KeepRunningUntilFailure>
</BehaviorTree>
</root>
