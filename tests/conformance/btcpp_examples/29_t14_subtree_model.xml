<!-- BehaviorTree.CPP 4.8.2 examples/t14_subtree_model.cpp:25 — tickWhileRunning() == SUCCESS, out_result 69 and out_state 'ACTIVE' in MainTree [modified: the example's two texts in one file, main_tree_to_execute added] -->
<root BTCPP_format="4" main_tree_to_execute="MainTree">

  <TreeNodesModel>
    <SubTree ID="MySub">
      <input_port name="sub_in_value" default="42"/>
      <input_port name="sub_in_name"/>
      <output_port name="sub_out_result" default="{out_result}"/>
      <output_port name="sub_out_state"/>
    </SubTree>
  </TreeNodesModel>

  <BehaviorTree ID="MySub">
    <Sequence>
      <ScriptCondition code="sub_in_value==42 &amp;&amp; sub_in_name=='john'" />
      <Script code="sub_out_result:=69; sub_out_state:='ACTIVE'" />
    </Sequence>
  </BehaviorTree>

  <BehaviorTree ID="MainTree">
    <Sequence>
      <Script code="in_name:= 'john' "/>
      <SubTree ID="MySub" sub_in_name="{in_name}"
                          sub_out_state="{out_state}"/>
      <ScriptCondition code=" out_result==69 &amp;&amp; out_state=='ACTIVE' " />
    </Sequence>
  </BehaviorTree>

</root>
