<!-- BehaviorTree.CPP 4.8.2 tests/gtest_blackboard.cpp:368 — final status SUCCESS, root blackboard my_value == false (bool) [modified: main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MySubtree">
    <Script code=" sub_value:=false " />
  </BehaviorTree>

  <BehaviorTree ID="MainTree">
    <Sequence>
      <Script code=" my_value:=true " />
      <SubTree ID="MySubtree" sub_value="{my_value}  "/>
    </Sequence>
  </BehaviorTree>
</root>
