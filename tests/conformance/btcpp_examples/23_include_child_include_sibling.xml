<!-- BehaviorTree.CPP 4.8.2 tests/trees/child/child_include_sibling.xml:1 — createTreeFromFile + tickWhileRunning() == SUCCESS (includes inlined) [modified: include element(s) replaced by the BehaviorTree(s) of tests/trees/child/child_no_include.xml] -->
<root BTCPP_format="4" main_tree_to_execute = "ChildIncludeSibling">
  <BehaviorTree ID="ChildNoInclude">
    <AlwaysSuccess />
  </BehaviorTree>

  <BehaviorTree ID="ChildIncludeSibling">
    <Sequence>
      <SubTree ID="ChildNoInclude" />
      <AlwaysSuccess />
    </Sequence>
  </BehaviorTree>
</root>
