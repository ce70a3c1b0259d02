<!-- BehaviorTree.CPP 4.8.2 tests/gtest_preconditions.cpp:481 — skip=true -> SKIPPED; skip=false -> SUCCESS; true -> SKIPPED; false -> SUCCESS [modified: main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
    <BehaviorTree ID="MainTree">
        <Sequence>
            <AlwaysSuccess _skipIf="skip"/>
        </Sequence>
    </BehaviorTree>
</root>
