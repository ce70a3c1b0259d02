<!-- BehaviorTree.CPP 4.8.2 tests/trees/parent_include_child.xml:1 — createTreeFromFile + tickWhileRunning() == SUCCESS (includes inlined) [modified: include element(s) replaced by the BehaviorTree(s) of tests/trees/child/child_no_include.xml] -->
<root BTCPP_format="4" main_tree_to_execute = "ParentIncludeChild">
  <BehaviorTree ID="ChildNoInclude">
    <AlwaysSuccess />
  </BehaviorTree>

  <BehaviorTree ID="ParentIncludeChild">
    <Sequence>
      <SubTree ID="ChildNoInclude" />
      <AlwaysSuccess />
    </Sequence>
  </BehaviorTree>
</root>
