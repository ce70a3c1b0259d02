<!-- BehaviorTree.CPP 4.8.2 tests/gtest_skipping.cpp:99 — root bb flag=true set from C++ before creation; tickWhileRunning() must return (no hang); expected SKIPPED [modified: main_tree_to_execute="Untitled" added] -->
<root BTCPP_format="4" main_tree_to_execute="Untitled">
  <BehaviorTree ID="Untitled">
    <ReactiveSequence>
      <AlwaysSuccess _skipIf="flag"/>
    </ReactiveSequence>
  </BehaviorTree>
</root>
