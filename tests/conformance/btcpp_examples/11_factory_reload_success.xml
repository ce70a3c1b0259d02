<!-- BehaviorTree.CPP 4.8.2 tests/gtest_factory.cpp:370 — final status SUCCESS [modified: main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <AlwaysSuccess/>
  </BehaviorTree>
</root>
