<!-- BehaviorTree.CPP 4.8.2 tests/gtest_postconditions.cpp:14 — final status SUCCESS; B == 42, C == 42, D == 42 (int) [modified: main_tree_to_execute="MainTree" added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">
    <BehaviorTree ID="MainTree">
        <Sequence>
            <Script code = "A:=1; B:=1; C:=1; D:=1" />

            <AlwaysSuccess _onSuccess="B=42"/>

            <ForceSuccess>
                <AlwaysSuccess _failureIf="A!=0" _onFailure="C=42"/>
            </ForceSuccess>

            <ForceSuccess>
                <AlwaysFailure _onFailure="D=42"/>
            </ForceSuccess>
        </Sequence>
    </BehaviorTree>
</root>
