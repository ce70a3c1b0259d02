<!-- BehaviorTree.CPP 4.8.2 tests/script_parser_test.cpp:431 — final status SUCCESS; A == 5, B == 6 (int) [modified: main_tree_to_execute="Main" added] -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Script code="A:=5;&#10;B:=6"/>
  </BehaviorTree>
</root>
