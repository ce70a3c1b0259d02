<!-- BehaviorTree.CPP 4.8.2 tests/gtest_subtree.cpp:354 (SubtreeNav2_Issue563) — tickOnce() == SUCCESS through three _autoremap subtrees [modified: SaySomething message="{x}" replaced by a ScriptCondition on x, the custom NaughtyNav2Node left out, main_tree_to_execute added] -->
<root BTCPP_format="4" main_tree_to_execute="Tree1">

    <BehaviorTree ID="Tree1">
      <Sequence>
        <SetBlackboard output_key="the_message" value="hello world"/>
        <SubTree ID="Tree2" _autoremap="true"/>
        <ScriptCondition code="reply == 'done'" />
      </Sequence>
    </BehaviorTree>

    <BehaviorTree ID="Tree2">
        <SubTree ID="Tree3" _autoremap="true"/>
    </BehaviorTree>

    <BehaviorTree ID="Tree3">
        <SubTree ID="Talker" _autoremap="true"/>
    </BehaviorTree>

    <BehaviorTree ID="Talker">
      <Sequence>
        <ScriptCondition code="the_message == 'hello world'" />
        <Script code=" reply:='done' "/>
      </Sequence>
    </BehaviorTree>

</root>
