<!-- BehaviorTree.CPP 4.8.2 tests/gtest_subtree.cpp:265 — tickOnce(); value == 1 in both subtree bb and MainTree bb (int) [modified: main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">

    <BehaviorTree ID="MainTree">
        <Sequence>
            <Script code = "value:=0" />
            <SubTree ID="mySubtree" value="{value}"  />
        </Sequence>
    </BehaviorTree>

    <BehaviorTree ID="mySubtree">
        <Script code = "value:=1" />
    </BehaviorTree>
</root>
