<!-- BehaviorTree.CPP 4.8.2 tests/gtest_postconditions.cpp:44 — final status FAILURE; x == 5, y == 5 (int) [modified: main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <Sequence>
      <Script code = "x:=0; y:=0" />
      <RetryUntilSuccessful num_attempts="5">
        <AlwaysFailure _onFailure="x  += 1"  _post="y  += 1" />
      </RetryUntilSuccessful>
    </Sequence>
  </BehaviorTree>
</root>
