<!-- BehaviorTree.CPP 4.8.2 tests/trees/parent_include_child_include_parent.xml:1 — createTreeFromFile + tickWhileRunning() == SUCCESS (includes inlined) [modified: include element(s) replaced by the BehaviorTree(s) of tests/trees/child/child_include_parent.xml, tests/trees/parent_no_include.xml] -->
<root BTCPP_format="4" main_tree_to_execute = "ParentIncludeChildIncludeParent">
  <BehaviorTree ID="ParentNoInclude">
    <AlwaysSuccess />
  </BehaviorTree>

  <BehaviorTree ID="ChildIncludeParent">
    <Sequence>
      <SubTree ID="ParentNoInclude" />
      <AlwaysSuccess />
    </Sequence>
  </BehaviorTree>

  <BehaviorTree ID="ParentIncludeChildIncludeParent">
    <Sequence>
      <SubTree ID="ChildIncludeParent" />
      <AlwaysSuccess />
    </Sequence>
  </BehaviorTree>
</root>
