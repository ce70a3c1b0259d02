<!-- BehaviorTree.CPP 4.8.2 tests/trees/parent_include_child_include_child.xml:1 — createTreeFromFile + tickWhileRunning() == SUCCESS (includes inlined) [modified: include element(s) replaced by the BehaviorTree(s) of tests/trees/child/child_include_child.xml, tests/trees/child/child/child_child_no_include.xml] -->
<root BTCPP_format="4" main_tree_to_execute = "ParentIncludeChildIncludeChild">
  <BehaviorTree ID="ChildChildNoInclude">
    <AlwaysSuccess />
  </BehaviorTree>

  <BehaviorTree ID="ChildIncludeChild">
    <Sequence>
      <SubTree ID="ChildChildNoInclude" />
      <AlwaysSuccess />
    </Sequence>
  </BehaviorTree>

  <BehaviorTree ID="ParentIncludeChildIncludeChild">
    <Sequence>
      <SubTree ID="ChildIncludeChild" />
      <AlwaysSuccess />
    </Sequence>
  </BehaviorTree>
</root>
