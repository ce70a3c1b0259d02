<!-- BehaviorTree.CPP 4.8.2 tests/trees/parent_no_include.xml:1 — createTreeFromFile + tickWhileRunning() == SUCCESS -->
<root BTCPP_format="4" main_tree_to_execute = "ParentNoInclude">
  <BehaviorTree ID="ParentNoInclude">
    <AlwaysSuccess />
  </BehaviorTree>
</root>
